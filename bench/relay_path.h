// SPDX-License-Identifier: MIT
//
// The latency benchmark's floor: the same bytes as the server path's frame to a raw relay doing no
// work (raw_relay.h), answered with as many bytes as the server answers with.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "base/result.h"
#include "latency_bench.h"
#include "latency_client.h"
#include "raw_relay.h"

namespace animera::bench {

class RelayPath {
 public:
  Status Start(RelayMode mode, size_t reply_bytes);
  void Stop() { relay_.reset(); }
  // One datagram there and back, counted in `report` unless it is null; false when no answer came
  // within the timeout.
  bool RoundTrip(std::span<const uint8_t> bytes, LatencyReport* report);

 private:
  std::unique_ptr<RawRelay> relay_;
  LatencyClient client_;
  std::vector<uint8_t> buffer_ = std::vector<uint8_t>(65536);
};

}  // namespace animera::bench
