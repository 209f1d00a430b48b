// SPDX-License-Identifier: MIT
//
// Control answers: acknowledgements and stats, encoded by the request's control protocol to fit one
// datagram, and the stats snapshot they carry. Control traffic: allocation is fine.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "base/latency_histogram.h"
#include "engine/engine_config.h"
#include "engine/outbox.h"
#include "protocols/control.h"
#include "protocols/drop_reason.h"

namespace animera::engine {

class StreamTable;
class OutputTable;
struct Output;

// Longer error messages are cut: an error that quotes a whole joint map must still fit an ack.
inline constexpr size_t kMaxAckMessage = 4096;

// The largest answer: one datagram, less what the shell appends to it (EngineConfig::datagram_trailer).
size_t MaxReply(const EngineConfig& config);

// An acknowledgement of the subscription to `stream` with `request_id`; `output`, when the subscription
// has one, adds the target's joint names and, for kOk, the coverage.
AckInfo MakeAck(std::string_view stream, uint64_t request_id, AckStatus status, std::string_view message, const Output* output,
                const EngineConfig& config);
// Encodes `ack` to fit MaxReply: without its conveniences (the coverage report and name lists) when it
// must, else an Error saying the answer is too large. Returns false in that last case.
bool EncodeAck(const ControlEncoder& encoder, AckInfo ack, const EngineConfig& config, std::vector<uint8_t>& out);
// Encodes `stats` to fit MaxReply, listing fewer streams (the most listened to and busiest first) when it
// must; streams_total still says how many there are.
void EncodeStats(const ControlEncoder& encoder, StatsInfo stats, const EngineConfig& config, std::vector<uint8_t>& out);

// What the engine has counted since it started.
struct EngineStats {
  uint64_t datagrams_in = 0, frames_in = 0;
  uint64_t kernel_runs = 0;     // one per output per source frame, however many addresses it goes to
  DropCounts drops{};           // all but send failures, which the outbox counts
  LatencyHistogram network_in;  // source send -> server receive (same host clock)
  LatencyHistogram capture;     // source capture -> source send
};

// The stats snapshot: the engine's counts, the outbox's sends, and every stream.
StatsInfo Snapshot(uint64_t uptime_ns, const EngineStats& stats, const SendCounts& sends, const StreamTable& streams,
                   const OutputTable& outputs, size_t subscriptions);

}  // namespace animera::engine
