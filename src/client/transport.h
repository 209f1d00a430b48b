// SPDX-License-Identifier: MIT
//
// The seam between a sender and the network: a Transport takes whole datagrams. UdpTransport is the
// real link; LossyTransport wraps another transport with a seeded, deterministic lossy link (drop,
// reorder, duplicate) so tests can put packet loss between a source and the server.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "base/result.h"
#include "net/endpoint.h"
#include "net/udp_socket.h"
#include "protocols/shared_key/shared_key.h"

namespace animera::client {

// How one send went, returned without allocating: senders call Send once per frame, and while no server
// listens every one of them may fail. message() spells it out, allocating, when someone asks.
class [[nodiscard]] SendStatus {
 public:
  enum class Kind : uint8_t {
    kOk,
    kSystem,              // the socket refused it: error() is the (positive) errno, destination() where it went
    kTooManyJoints,       // a frame of count() rotations; at most limit() are accepted
    kJointCountMismatch,  // a frame of count() rotations for an announced skeleton of limit() joints
    kRejected,            // a test transport's refusal
  };

  SendStatus() = default;
  static SendStatus System(int error, const net::Endpoint& destination);
  static SendStatus Frame(Kind kind, size_t count, size_t limit);
  static SendStatus Rejected() { return SendStatus(Kind::kRejected); }

  bool ok() const { return kind_ == Kind::kOk; }
  explicit operator bool() const { return ok(); }
  Kind kind() const { return kind_; }
  int error() const { return error_; }
  const net::Endpoint& destination() const { return destination_; }
  size_t count() const { return count_; }
  size_t limit() const { return limit_; }
  // "send to 127.0.0.1:47800: Connection refused", "a frame of 31 rotations, but ...", "" when ok.
  std::string message() const;

 private:
  explicit SendStatus(Kind kind) : kind_(kind) {}
  Kind kind_ = Kind::kOk;
  int error_ = 0;
  size_t count_ = 0, limit_ = 0;
  net::Endpoint destination_;
};

class Transport {
 public:
  virtual ~Transport() = default;
  // Sends one datagram; the span is only read during the call. A failure carries the destination and
  // the system's reason (a full socket buffer included: nothing is queued).
  virtual SendStatus Send(std::span<const uint8_t> datagram) = 0;
};

// A UDP socket sending to one destination. Connected by default, so the kernel routes once and an
// ICMP "port unreachable" (no server listening) comes back as an error on a later Send.
class UdpTransport final : public Transport {
 public:
  struct Options {
    bool connect = true;
    net::SocketOptions socket;
    std::optional<SharedKey> key = std::nullopt;  // set: every datagram leaves with its tag (protocols/shared_key/shared_key.h)
  };

  // Binds an ephemeral port of the destination's family.
  static Result<std::unique_ptr<UdpTransport>> Open(const net::Endpoint& destination, const Options& options);
  static Result<std::unique_ptr<UdpTransport>> Open(const net::Endpoint& destination) {
    return Open(destination, Options{});
  }

  SendStatus Send(std::span<const uint8_t> datagram) override;

  const net::Endpoint& destination() const { return destination_; }
  net::UdpSocket& socket() { return socket_; }

 private:
  UdpTransport(net::UdpSocket socket, net::Endpoint destination, const Options& options)
      : socket_(std::move(socket)), destination_(destination), connected_(options.connect), key_(options.key) {}
  net::UdpSocket socket_;
  net::Endpoint destination_;
  bool connected_ = false;
  std::optional<SharedKey> key_;
};

// Wraps `inner` with a lossy link. For each datagram, in this order and with one draw each from a
// std::mt19937_64 seeded with `seed` (so a seed always gives the same decisions):
//   - drop (probability `drop`): discarded;
//   - duplicate (`duplicate`): sent twice, byte-identical, back to back;
//   - reorder (`reorder`): held back and sent right after the next datagram that is not dropped, i.e.
//     the two neighbours swap. Only one datagram is held at a time: a datagram arriving while another
//     is held is never held itself, so of the datagrams kept a share of reorder / (1 + reorder) is
//     held back. Flush() (or the destructor) sends a held datagram.
// Probabilities are clamped to [0, 1]. The held datagram is copied into a buffer reused across calls.
class LossyTransport final : public Transport {
 public:
  struct Counts {
    uint64_t offered = 0;     // datagrams given to Send
    uint64_t dropped = 0;
    uint64_t duplicated = 0;  // datagrams sent twice
    uint64_t reordered = 0;   // datagrams held back behind their successor
    uint64_t forwarded = 0;   // calls made to the inner transport (duplicates count twice)
  };

  LossyTransport(std::unique_ptr<Transport> inner, uint64_t seed, double drop_probability,
                 double reorder_probability, double duplicate_probability);
  ~LossyTransport() override;

  // The status of the inner transport's first failing send of this datagram (and of a held one it
  // releases); a dropped datagram reports ok.
  SendStatus Send(std::span<const uint8_t> datagram) override;
  // Sends the held datagram, if any.
  SendStatus Flush();

  const Counts& counts() const { return counts_; }
  bool holding() const { return held_; }
  Transport& inner() { return *inner_; }

 private:
  bool Draw(double probability);
  SendStatus Forward(std::span<const uint8_t> datagram, bool twice);

  std::unique_ptr<Transport> inner_;
  std::mt19937_64 random_;
  double drop_, reorder_, duplicate_;
  std::vector<uint8_t> held_bytes_;
  bool held_ = false;
  bool held_twice_ = false;
  Counts counts_;
};

}  // namespace animera::client
