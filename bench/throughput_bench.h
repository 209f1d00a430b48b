// SPDX-License-Identifier: MIT
//
// `animera bench throughput`: the highest frame rate one server core sustains with under 0.1% loss,
// against a raw batched relay (recvmmsg/sendmmsg, no work) measured in the same run on the same core.
// The server (or relay) thread is pinned to one CPU and the load generator to another, so "one core"
// means one core. Also fan-out (one stream to 1, 4, 16 subscribers, each with its own target skeleton,
// so its own retarget), fan-out to identical subscribers (one shared output: one kernel run and one
// encoding per frame, sent to each), many streams (1, 4, 16 performers), and the server's peak
// resident memory.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "base/result.h"
#include "net/endpoint.h"

namespace animera::bench {

struct ThroughputBenchOptions {
  size_t joints = 150;
  double step_seconds = 0.5;          // how long each offered rate is held
  double loss_limit = 0.001;          // sustained: less than this share of frames lost
  std::vector<size_t> fan_outs{1, 4, 16, 64};
  std::vector<size_t> identical_fan_outs{16, 64};  // subscribers asking for the same output
  std::vector<size_t> stream_counts{1, 4, 16};
  bool quick = false;                 // a few short steps, for smoke tests
  std::string svg_path;               // the throughput curves, when set
};

struct RatePoint {
  double offered = 0;    // frames per second actually sent, all streams
  double delivered = 0;  // frames per second received, summed over subscribers
  double loss = 0;       // share of expected frames that did not arrive
};

struct ThroughputCase {
  std::string name;      // "server 1x1", "raw 1x1", "server fan-out 16", ...
  size_t streams = 1, subscribers = 1;
  double sustained = 0;  // highest offered frame rate (frames/s, all streams) with loss under the limit
  bool generator_limited = false;  // the load generator could not offer more: the system's limit is higher
  std::vector<RatePoint> curve;
};

// Server against raw relay at one fan-out. A side the load generator capped is only a lower bound on
// its own rate, so the ratio is exact only when neither side was capped.
enum class RatioBound { kExact, kAtLeast /* server capped */, kAtMost /* raw capped */, kUnknown /* both */ };

struct ThroughputRatio {
  size_t subscribers = 1;
  bool identical = false;  // the subscribers share one output
  double server_over_raw = 0;
  RatioBound bound = RatioBound::kExact;
};

struct ThroughputReport {
  ThroughputBenchOptions options;
  std::vector<ThroughputCase> cases;
  std::vector<ThroughputRatio> ratios;  // one per fan-out, in options.fan_outs order
  uint64_t peak_rss_bytes = 0;        // VmHWM of a server process serving rss_streams x rss_subscribers
  size_t rss_streams = 16, rss_subscribers = 16;  // --quick too: the smoke run reaches the full case
  uint64_t baseline_rss_bytes = 0;    // VmHWM before any server ran
};

Result<ThroughputReport> RunThroughputBench(const ThroughputBenchOptions& options);

// A fixed load on a running server: `streams` streams at `rate` frames per second in all, each to
// `per_stream` subscribers of their own (each its own character, or, `identical`, all one character:
// one shared output); what was offered, delivered and lost.
Result<RatePoint> OfferLoad(const net::Endpoint& ingress, const net::Endpoint& subscribers, size_t streams, size_t per_stream,
                            size_t joints, double rate, double seconds, bool identical = false);
// The peak resident memory (VmHWM) of a separate `animera serve` process under such a load.
Result<uint64_t> MeasureServerPeakRss(size_t streams, size_t per_stream, size_t joints, double rate_per_stream, double seconds);
std::string FormatThroughputReport(const ThroughputReport& report);
Status WriteThroughputSvg(const std::string& path, const ThroughputReport& report);

}  // namespace animera::bench
