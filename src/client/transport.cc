// SPDX-License-Identifier: MIT
#include "client/transport.h"

#include <algorithm>

namespace animera::client {

Result<std::unique_ptr<UdpTransport>> UdpTransport::Open(const net::Endpoint& destination, const Options& options) {
  if (!destination.valid()) return MakeError("udp transport: no destination address");
  Result<net::UdpSocket> socket = net::UdpSocket::Bind(net::Endpoint::Any(destination.family(), 0), options.socket);
  if (!socket) return socket.error();
  if (options.connect) {
    if (Status s = socket->Connect(destination); !s) return s.error();
  }
  return std::unique_ptr<UdpTransport>(new UdpTransport(std::move(*socket), destination, options));
}

SendStatus SendStatus::System(int error, const net::Endpoint& destination) {
  SendStatus s(Kind::kSystem);
  s.error_ = error;
  s.destination_ = destination;
  return s;
}

SendStatus SendStatus::Frame(Kind kind, size_t count, size_t limit) {
  SendStatus s(kind);
  s.count_ = count;
  s.limit_ = limit;
  return s;
}

std::string SendStatus::message() const {
  switch (kind_) {
    case Kind::kOk: return "";
    case Kind::kSystem: return "send to " + destination_.ToString() + ": " + net::ErrnoText(error_);
    case Kind::kTooManyJoints:
      return "a frame of " + std::to_string(count_) + " rotations; at most " + std::to_string(limit_) + " are accepted";
    case Kind::kJointCountMismatch:
      return "a frame of " + std::to_string(count_) + " rotations, but the announced skeleton has " +
             std::to_string(limit_) + " joints";
    case Kind::kRejected: return "the transport rejected the datagram";
  }
  return "";
}

SendStatus UdpTransport::Send(std::span<const uint8_t> datagram) {
  SharedKey::Tag tag;
  std::span<const uint8_t> trailer;
  if (key_) tag = key_->TagOf(datagram), trailer = tag;
  const int rc = connected_ ? socket_.Send(datagram, trailer) : socket_.SendTo(datagram, destination_, trailer);
  if (rc < 0) return SendStatus::System(-rc, destination_);
  return SendStatus();
}

LossyTransport::LossyTransport(std::unique_ptr<Transport> inner, uint64_t seed, double drop_probability,
                               double reorder_probability, double duplicate_probability)
    : inner_(std::move(inner)),
      random_(seed),
      drop_(std::clamp(drop_probability, 0.0, 1.0)),
      reorder_(std::clamp(reorder_probability, 0.0, 1.0)),
      duplicate_(std::clamp(duplicate_probability, 0.0, 1.0)) {}

LossyTransport::~LossyTransport() {
  // A datagram still held back would otherwise be a loss the test did not ask for.
  (void)Flush();
}

bool LossyTransport::Draw(double probability) {
  // 53 random bits as a double in [0, 1): the same decisions on every standard library, which
  // std::uniform_real_distribution does not promise.
  const double u = static_cast<double>(random_() >> 11) * 0x1.0p-53;
  return u < probability;
}

SendStatus LossyTransport::Forward(std::span<const uint8_t> datagram, bool twice) {
  ++counts_.forwarded;
  SendStatus status = inner_->Send(datagram);
  if (twice) {
    ++counts_.forwarded;
    const SendStatus again = inner_->Send(datagram);
    if (status.ok()) status = again;
  }
  return status;
}

SendStatus LossyTransport::Send(std::span<const uint8_t> datagram) {
  ++counts_.offered;
  // All three draws happen for every datagram, so one decision never shifts the stream of the others.
  const bool drop = Draw(drop_);
  const bool duplicate = Draw(duplicate_);
  const bool reorder = Draw(reorder_);
  if (drop) {
    ++counts_.dropped;
    return SendStatus();
  }
  if (duplicate) ++counts_.duplicated;
  if (reorder && !held_) {
    ++counts_.reordered;
    held_bytes_.assign(datagram.begin(), datagram.end());
    held_ = true;
    held_twice_ = duplicate;
    return SendStatus();
  }
  SendStatus status = Forward(datagram, duplicate);
  if (held_) {
    held_ = false;
    const SendStatus released = Forward(held_bytes_, held_twice_);
    if (status.ok()) status = released;
  }
  return status;
}

SendStatus LossyTransport::Flush() {
  if (!held_ || inner_ == nullptr) return SendStatus();
  held_ = false;
  return Forward(held_bytes_, held_twice_);
}

}  // namespace animera::client
