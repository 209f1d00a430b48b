// SPDX-License-Identifier: MIT
//
// `animera bench flood`: a live stream under a flood of Subscribes. A server process of its own
// (server_process.h) receives a 120 fps capture (the built-in cmu skeleton) and serves one live
// subscriber (client::Subscriber, onto humanik). After a quiet phase, a flooder sends Subscribes with
// inline 1024-joint skeletons from many source addresses at once (sockets bound to 127.1.0.0/16, as a
// forger on the network would send them), then the stream goes on. Reported: the live subscriber's
// frames kept, its largest gap between frames and its latency percentiles (capture to receipt), quiet
// and during the flood, side by side; the server's resident memory; what the server counted. Before the
// quiet phase, how long control traffic takes with the stream live.
//
// `proven`: the flooder also answers every Challenge, as real hosts would, so the server reads the
// skeletons and builds their retargets within its per-host limits.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "base/latency_histogram.h"
#include "base/result.h"

namespace animera::bench {

struct FloodBenchOptions {
  size_t subscribes = 1100;
  size_t joints = 1024;       // of each flooding Subscribe's inline skeleton
  size_t hosts = 100;         // distinct source addresses the flood comes from
  double rate_hz = 120;       // of the live stream
  double quiet_seconds = 3, flood_seconds = 3;
  bool proven = false;
  int realtime_priority = 0;  // the server's `--realtime-priority`; 0: not given (serve's default: 10 where allowed)
  double clock_hz = 0;        // each flooding Subscribe asks for a clock delivery of its own at this rate; 0: latest
};

struct FloodPhase {
  uint64_t sent = 0, kept = 0;  // frames the source sent, frames the live reader saw (by capture time)
  uint64_t max_gap_ns = 0;      // between consecutive frames the subscriber kept
  LatencyHistogram latency;     // capture -> subscriber receipt (one host: one clock)
};

struct FloodReport {
  FloodBenchOptions options;
  FloodPhase quiet, flood;
  uint64_t flood_bytes = 0, flood_datagrams = 0;  // what the flooder sent
  uint64_t answer_bytes = 0, answers = 0;         // what came back to the flooder's sockets
  uint64_t peak_rss = 0, rss_after = 0;           // the server process's, bytes
  uint64_t unproven = 0, limited = 0;             // the server's drop counts (Stats)
  // Control traffic with the stream live, before the flood: a StatsRequest answered, and a new
  // subscriber's whole Subscribe (Challenge, then Ok from the shared output), each timed by the client.
  LatencyHistogram stats_round_trip, subscribe_to_ok;
  uint32_t subscribers_after = 0;
};

Result<FloodReport> RunFloodBench(const FloodBenchOptions& options);
// A table for people, then, as the last line, one JSON object with every figure.
std::string FormatFloodReport(const FloodReport& report);

// `animera bench overload`: the same live stream and subscriber while the server is offered twice the
// frame rate it sustains (the most it delivered in rising 1 s steps, unless given) for `seconds`:
// one stream of `joints` joints to one subscriber of its own. Reported: the live subscriber quiet,
// during and after the overload; the server's resident memory sampled every second; and how long after
// the overload ends its latency is back at its quiet p99.
struct OverloadBenchOptions {
  double seconds = 60;
  size_t joints = 150;
  double sustained_fps = 0;  // 0: measure it
  double probe_rate_hz = 120;
};

struct OverloadReport {
  OverloadBenchOptions options;
  double sustained_fps = 0, offered_fps = 0, delivered_fps = 0;
  FloodPhase quiet, overload, after;  // overload: from its second second on
  std::vector<uint64_t> rss_samples;  // bytes, once a second during the overload
  uint64_t rss_before = 0, rss_after = 0;
  uint64_t recovery_ns = 0;
};

Result<OverloadReport> RunOverloadBench(const OverloadBenchOptions& options);
std::string FormatOverloadReport(const OverloadReport& report);

}  // namespace animera::bench
