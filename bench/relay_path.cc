// SPDX-License-Identifier: MIT
#include "relay_path.h"

#include <utility>

#include "net/udp_socket.h"

namespace animera::bench {

Status RelayPath::Start(RelayMode mode, size_t reply_bytes) {
  Result<std::unique_ptr<RawRelay>> relay = RawRelay::Start(mode, reply_bytes);
  if (!relay) return relay.error();
  relay_ = std::move(*relay);
  Result<LatencyClient> client = LatencyClient::Open(mode == RelayMode::kBusyPoll);
  if (!client) return client.error();
  client_ = std::move(*client);
  return Ok{};
}

bool RelayPath::RoundTrip(std::span<const uint8_t> bytes, LatencyReport* report) {
  const uint64_t sent = net::MonotonicNowNs();
  client_.Send(bytes, relay_->endpoint());
  const ssize_t n = client_.Receive(buffer_.data(), buffer_.size(), sent + kLatencyTimeoutNs);
  const uint64_t received = net::MonotonicNowNs();
  if (report != nullptr) ++report->raw.sent;
  if (n < 0) {
    if (report != nullptr) ++report->raw.lost;
    client_.Drain(buffer_.data(), buffer_.size());
    return false;
  }
  if (report != nullptr) report->raw.round_trip.Record(received - sent);
  return true;
}

}  // namespace animera::bench
