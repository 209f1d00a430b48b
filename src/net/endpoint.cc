// SPDX-License-Identifier: MIT
#include "net/endpoint.h"

#include <arpa/inet.h>
#include <netdb.h>

#include <charconv>
#include <cstring>

namespace animera::net {
namespace {

Error ParseError(std::string_view text, const std::string& why) {
  return MakeError("endpoint '" + std::string(text) + "': " + why);
}

// FNV-1a: endpoints hash a handful of bytes, and this spreads ports and addresses well enough.
void Mix(size_t& h, const void* data, size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= static_cast<size_t>(1099511628211ull);
  }
}

}  // namespace

Endpoint::Endpoint() {
  // Zero every byte, not just the first union member, so padding never differs between equal endpoints.
  std::memset(&address_, 0, sizeof address_);
  address_.any.sa_family = AF_UNSPEC;
}

Endpoint Endpoint::V4(uint32_t host_order_address, uint16_t port) {
  Endpoint e;
  e.address_.v4.sin_family = AF_INET;
  e.address_.v4.sin_addr.s_addr = htonl(host_order_address);
  e.address_.v4.sin_port = htons(port);
  return e;
}

Endpoint Endpoint::V6(const in6_addr& address, uint16_t port) {
  Endpoint e;
  e.address_.v6.sin6_family = AF_INET6;
  e.address_.v6.sin6_addr = address;
  e.address_.v6.sin6_port = htons(port);
  return e;
}

Result<Endpoint> Endpoint::Parse(std::string_view text, uint16_t default_port) {
  // "[v6]" and "host" lack a port; "[v6]:port" and "host:port" have one.
  const bool bracketed = !text.empty() && text[0] == '[';
  const bool has_port = bracketed ? text.find("]:") != std::string_view::npos : text.find(':') != std::string_view::npos;
  if (has_port) return Parse(text);
  return Parse(std::string(text) + ":" + std::to_string(default_port));
}

Endpoint Endpoint::LoopbackV4(uint16_t port) { return V4(INADDR_LOOPBACK, port); }
Endpoint Endpoint::LoopbackV6(uint16_t port) { return V6(in6addr_loopback, port); }
Endpoint Endpoint::AnyV4(uint16_t port) { return V4(INADDR_ANY, port); }
Endpoint Endpoint::AnyV6(uint16_t port) { return V6(in6addr_any, port); }

Endpoint Endpoint::Any(int family, uint16_t port) { return family == AF_INET6 ? AnyV6(port) : AnyV4(port); }

Endpoint Endpoint::FromSockaddr(const sockaddr* address, socklen_t length) {
  Endpoint e;
  if (address == nullptr) return e;
  if (address->sa_family == AF_INET && length >= static_cast<socklen_t>(sizeof(sockaddr_in))) {
    std::memcpy(&e.address_.v4, address, sizeof(sockaddr_in));
    std::memset(e.address_.v4.sin_zero, 0, sizeof e.address_.v4.sin_zero);
  } else if (address->sa_family == AF_INET6 && length >= static_cast<socklen_t>(sizeof(sockaddr_in6))) {
    std::memcpy(&e.address_.v6, address, sizeof(sockaddr_in6));
  }
  return e;
}

Result<Endpoint> Endpoint::Parse(std::string_view text) {
  std::string_view host, port_text;
  bool bracketed = false;
  if (!text.empty() && text.front() == '[') {
    const size_t close = text.find(']');
    if (close == std::string_view::npos) return ParseError(text, "'[' without a closing ']'");
    host = text.substr(1, close - 1);
    if (close + 1 >= text.size() || text[close + 1] != ':') {
      return ParseError(text, "expected ':port' after the bracketed address");
    }
    port_text = text.substr(close + 2);
    bracketed = true;
  } else {
    const size_t colon = text.rfind(':');
    if (colon == std::string_view::npos) return ParseError(text, "expected host:port, e.g. 127.0.0.1:47800");
    host = text.substr(0, colon);
    port_text = text.substr(colon + 1);
    if (host.find(':') != std::string_view::npos) {
      return ParseError(text, "an IPv6 address needs brackets, e.g. [::1]:47800");
    }
  }
  if (host.empty()) return ParseError(text, "the host is empty");
  if (port_text.empty()) return ParseError(text, "the port is empty");

  unsigned port = 0;
  const auto [end, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
  if (ec != std::errc() || end != port_text.data() + port_text.size()) {
    return ParseError(text, "port '" + std::string(port_text) + "' is not a number");
  }
  if (port > 65535) return ParseError(text, "port " + std::string(port_text) + " is larger than 65535");

  const std::string host_string(host);
  addrinfo hints{};
  hints.ai_socktype = SOCK_DGRAM;
  if (bracketed) {
    // Numeric only: brackets mean an IPv6 literal, and getaddrinfo (unlike inet_pton) reads a "%scope".
    hints.ai_family = AF_INET6;
    hints.ai_flags = AI_NUMERICHOST;
  } else {
    in_addr v4{};
    if (inet_pton(AF_INET, host_string.c_str(), &v4) == 1) {
      Endpoint e = AnyV4(static_cast<uint16_t>(port));
      e.address_.v4.sin_addr = v4;
      return e;
    }
    hints.ai_family = AF_UNSPEC;
  }
  addrinfo* found = nullptr;
  const int rc = getaddrinfo(host_string.c_str(), nullptr, &hints, &found);
  if (rc != 0) {
    if (bracketed) return ParseError(text, "'" + host_string + "' is not an IPv6 address");
    return ParseError(text, "cannot resolve '" + host_string + "': " + gai_strerror(rc));
  }
  Endpoint v4, v6;
  for (const addrinfo* a = found; a != nullptr; a = a->ai_next) {
    if (a->ai_family == AF_INET && !v4.valid()) v4 = FromSockaddr(a->ai_addr, a->ai_addrlen);
    if (a->ai_family == AF_INET6 && !v6.valid()) v6 = FromSockaddr(a->ai_addr, a->ai_addrlen);
  }
  freeaddrinfo(found);
  const Endpoint& chosen = v4.valid() ? v4 : v6;
  if (!chosen.valid()) return ParseError(text, "'" + host_string + "' has no IPv4 or IPv6 address");
  return chosen.WithPort(static_cast<uint16_t>(port));
}

uint16_t Endpoint::port() const {
  if (is_v4()) return ntohs(address_.v4.sin_port);
  if (is_v6()) return ntohs(address_.v6.sin6_port);
  return 0;
}

bool Endpoint::is_unspecified() const {
  if (is_v4()) return address_.v4.sin_addr.s_addr == htonl(INADDR_ANY);
  if (is_v6()) return IN6_IS_ADDR_UNSPECIFIED(&address_.v6.sin6_addr);
  return true;
}

std::span<const uint8_t> Endpoint::host_bytes() const {
  if (is_v4()) return {reinterpret_cast<const uint8_t*>(&address_.v4.sin_addr), 4};
  if (is_v6()) {
    const uint8_t* a = address_.v6.sin6_addr.s6_addr;
    if (IN6_IS_ADDR_V4MAPPED(&address_.v6.sin6_addr)) return {a + 12, 4};
    return {a, 16};
  }
  return {};
}

bool Endpoint::SameHost(const Endpoint& other) const {
  const std::span<const uint8_t> a = host_bytes(), b = other.host_bytes();
  if (a.size() != b.size() || std::memcmp(a.data(), b.data(), a.size()) != 0) return false;
  // Link-local IPv6 addresses are per interface.
  return a.size() != 16 || address_.v6.sin6_scope_id == other.address_.v6.sin6_scope_id;
}

bool Endpoint::is_loopback() const {
  if (is_v4()) return (ntohl(address_.v4.sin_addr.s_addr) >> 24) == 127;
  if (is_v6()) {
    const in6_addr& a = address_.v6.sin6_addr;
    if (IN6_IS_ADDR_LOOPBACK(&a)) return true;
    return IN6_IS_ADDR_V4MAPPED(&a) && a.s6_addr[12] == 127;  // ::ffff:127.x.y.z
  }
  return false;
}

bool Endpoint::is_multicast() const {
  if (is_v4()) return (ntohl(address_.v4.sin_addr.s_addr) >> 28) == 0xE;
  if (is_v6()) return IN6_IS_ADDR_MULTICAST(&address_.v6.sin6_addr);
  return false;
}

Endpoint Endpoint::WithPort(uint16_t port) const {
  Endpoint e = *this;
  if (is_v4()) e.address_.v4.sin_port = htons(port);
  if (is_v6()) e.address_.v6.sin6_port = htons(port);
  return e;
}

socklen_t Endpoint::sockaddr_length() const {
  if (is_v4()) return sizeof(sockaddr_in);
  if (is_v6()) return sizeof(sockaddr_in6);
  return 0;
}

std::string Endpoint::ToString() const {
  char text[INET6_ADDRSTRLEN] = {};
  if (is_v4()) {
    inet_ntop(AF_INET, &address_.v4.sin_addr, text, sizeof text);
    return std::string(text) + ":" + std::to_string(port());
  }
  if (is_v6()) {
    inet_ntop(AF_INET6, &address_.v6.sin6_addr, text, sizeof text);
    std::string out = "[" + std::string(text);
    if (address_.v6.sin6_scope_id != 0) out += "%" + std::to_string(address_.v6.sin6_scope_id);
    return out + "]:" + std::to_string(port());
  }
  return "(none)";
}

bool operator==(const Endpoint& a, const Endpoint& b) {
  if (a.family() != b.family()) return false;
  if (a.is_v4()) {
    return a.address_.v4.sin_port == b.address_.v4.sin_port && a.address_.v4.sin_addr.s_addr == b.address_.v4.sin_addr.s_addr;
  }
  if (a.is_v6()) {
    return a.address_.v6.sin6_port == b.address_.v6.sin6_port && a.address_.v6.sin6_scope_id == b.address_.v6.sin6_scope_id &&
           std::memcmp(&a.address_.v6.sin6_addr, &b.address_.v6.sin6_addr, sizeof(in6_addr)) == 0;
  }
  return true;
}

size_t Endpoint::Hash() const {
  size_t h = static_cast<size_t>(14695981039346656037ull);
  const sa_family_t f = address_.any.sa_family;
  Mix(h, &f, sizeof f);
  if (is_v4()) {
    Mix(h, &address_.v4.sin_port, sizeof address_.v4.sin_port);
    Mix(h, &address_.v4.sin_addr, sizeof address_.v4.sin_addr);
  } else if (is_v6()) {
    Mix(h, &address_.v6.sin6_port, sizeof address_.v6.sin6_port);
    Mix(h, &address_.v6.sin6_addr, sizeof address_.v6.sin6_addr);
    Mix(h, &address_.v6.sin6_scope_id, sizeof address_.v6.sin6_scope_id);
  }
  return h;
}

}  // namespace animera::net
