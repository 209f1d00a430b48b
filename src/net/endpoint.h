// SPDX-License-Identifier: MIT
//
// A UDP endpoint: an IPv4 or IPv6 address and a port, stored as the sockaddr the kernel takes, so a
// received sender can be sent back to without conversion. Trivially copyable and small (28 bytes);
// usable as an unordered_map key (std::hash<Endpoint> below).
#pragma once

#include <netinet/in.h>
#include <sys/socket.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <string_view>

#include "base/result.h"

namespace animera::net {

class Endpoint {
 public:
  // An empty endpoint (family AF_UNSPEC): valid() is false, ToString() is "(none)".
  Endpoint();

  // "127.0.0.1:47800", "[::1]:47800", "[fe80::1%eth0]:47800" or "localhost:47800". A numeric address
  // is taken as written; otherwise the host is resolved with getaddrinfo and the first IPv4 result is
  // preferred (a server bound to 0.0.0.0 is then reachable), else the first IPv6 one. Port 0 is
  // allowed (an ephemeral port when binding). IPv6 addresses need brackets. Errors quote the text and
  // say what is wrong with it.
  static Result<Endpoint> Parse(std::string_view text);
  // As Parse, and "host" or "[v6]" without a port take `default_port`.
  static Result<Endpoint> Parse(std::string_view text, uint16_t default_port);

  static Endpoint LoopbackV4(uint16_t port);  // 127.0.0.1
  static Endpoint LoopbackV6(uint16_t port);  // ::1
  static Endpoint AnyV4(uint16_t port);       // 0.0.0.0
  static Endpoint AnyV6(uint16_t port);       // ::
  // The wildcard address of `family` (AF_INET or AF_INET6), e.g. to bind a client socket that talks to
  // a server of that family.
  static Endpoint Any(int family, uint16_t port);

  // From a kernel address (recvmmsg's msg_name, getsockname). Families other than AF_INET and
  // AF_INET6, or a length too short for the family, give an empty endpoint.
  static Endpoint FromSockaddr(const sockaddr* address, socklen_t length);

  bool valid() const { return family() != AF_UNSPEC; }
  int family() const { return address_.any.sa_family; }
  bool is_v4() const { return family() == AF_INET; }
  bool is_v6() const { return family() == AF_INET6; }
  uint16_t port() const;  // host byte order
  bool is_unspecified() const;  // 0.0.0.0 or ::, the wildcard
  bool is_loopback() const;     // 127.0.0.0/8, ::1 or an IPv4-mapped 127.x.y.z
  bool is_multicast() const;    // 224.0.0.0/4 or ff00::/8: a group, joined rather than bound
  // The host's address bytes (4 or 16), an IPv4-mapped IPv6 address (::ffff:a.b.c.d, what a dual-stack
  // socket reports for an IPv4 peer) as its 4 IPv4 bytes; empty for an empty endpoint.
  std::span<const uint8_t> host_bytes() const;
  // Same host, whatever the port: limits and source binding are per host, a port is free to change.
  bool SameHost(const Endpoint& other) const;
  Endpoint WithPort(uint16_t port) const;

  const sockaddr* sockaddr_ptr() const { return &address_.any; }
  socklen_t sockaddr_length() const;  // 0 for an empty endpoint

  // "127.0.0.1:47800" or "[::1]:47800" (with "%<scope id>" for a scoped IPv6 address): Parse reads it back.
  std::string ToString() const;

  // Same family, address, port (and IPv6 scope id); flow info is ignored.
  friend bool operator==(const Endpoint& a, const Endpoint& b);
  size_t Hash() const;

 private:
  static Endpoint V4(uint32_t host_order_address, uint16_t port);
  static Endpoint V6(const in6_addr& address, uint16_t port);
  union Address {
    sockaddr any;
    sockaddr_in v4;
    sockaddr_in6 v6;
  };
  Address address_;
};

}  // namespace animera::net

template <>
struct std::hash<animera::net::Endpoint> {
  size_t operator()(const animera::net::Endpoint& e) const noexcept { return e.Hash(); }
};
