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
  return std::unique_ptr<UdpTransport>(new UdpTransport(std::move(*socket), destination, options.connect));
}

Status UdpTransport::Send(std::span<const uint8_t> datagram) {
  const int rc = connected_ ? socket_.Send(datagram) : socket_.SendTo(datagram, destination_);
  if (rc < 0) return MakeError("send to " + destination_.ToString() + ": " + net::ErrnoText(rc));
  return Ok{};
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

Status LossyTransport::Forward(std::span<const uint8_t> datagram, bool twice) {
  ++counts_.forwarded;
  Status status = inner_->Send(datagram);
  if (twice) {
    ++counts_.forwarded;
    Status again = inner_->Send(datagram);
    if (status.ok()) status = std::move(again);
  }
  return status;
}

Status LossyTransport::Send(std::span<const uint8_t> datagram) {
  ++counts_.offered;
  // All three draws happen for every datagram, so one decision never shifts the stream of the others.
  const bool drop = Draw(drop_);
  const bool duplicate = Draw(duplicate_);
  const bool reorder = Draw(reorder_);
  if (drop) {
    ++counts_.dropped;
    return Ok{};
  }
  if (duplicate) ++counts_.duplicated;
  if (reorder && !held_) {
    ++counts_.reordered;
    held_bytes_.assign(datagram.begin(), datagram.end());
    held_ = true;
    held_twice_ = duplicate;
    return Ok{};
  }
  Status status = Forward(datagram, duplicate);
  if (held_) {
    held_ = false;
    Status released = Forward(held_bytes_, held_twice_);
    if (status.ok()) status = std::move(released);
  }
  return status;
}

Status LossyTransport::Flush() {
  if (!held_ || inner_ == nullptr) return Ok{};
  held_ = false;
  return Forward(held_bytes_, held_twice_);
}

}  // namespace animera::client
