// SPDX-License-Identifier: MIT
//
// `animera bench fanout`: one stream to N receivers, as N unicast destinations against one multicast
// destination (a group on `lo` that the N receivers join), side by side in one run. A server process of
// its own (server_process.h) takes a capture-rate stream of the built-in cmu skeleton, retargeted onto
// humanik, for each N. Reported per case: the server's CPU time per source frame (every thread's, from
// /proc/PID/task/*/schedstat, the median of one-second windows), the TargetFrame datagrams and bytes it
// put on the wire per source frame (counted where they arrive: each unicast copy is a datagram of its
// own, a group's datagram is one whatever the receivers), and the share of frames the worst receiver got.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "base/result.h"

namespace animera::bench {

struct FanoutBenchOptions {
  std::vector<size_t> receivers = {1, 4, 16, 64};
  double rate_hz = 1000;  // source frames per second
  double seconds = 3;     // per case
};

struct FanoutCase {
  size_t receivers = 0;
  bool multicast = false;
  uint64_t frames_sent = 0;
  double cpu_ns_per_frame = 0;      // median of the windows
  double datagrams_per_frame = 0;   // TargetFrame datagrams on the wire per source frame
  double bytes_per_frame = 0;       // their bytes, with UDP and IPv4 headers (28 bytes each)
  double worst_share = 0;           // frames the receiver that got fewest got, over frames sent
};

struct FanoutReport {
  FanoutBenchOptions options;
  std::vector<FanoutCase> cases;  // per N: unicast, then multicast
};

Result<FanoutReport> RunFanoutBench(const FanoutBenchOptions& options);
// A table for people, then, as the last line, one JSON object with every figure.
std::string FormatFanoutReport(const FanoutReport& report);

}  // namespace animera::bench
