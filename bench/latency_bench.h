// SPDX-License-Identifier: MIT
//
// `animera bench latency`: round trips through the server against round trips through a raw relay doing
// no work (raw_relay.h), interleaved frame by frame in one run so both meet the same machine. One client
// thread sends a timestamped source frame, waits for its answer, and records the round trip and, for
// the server, the stages its timestamps reveal; even frames go to the server, odd ones to the relay.
// With `vmc`, the server's answer is VMC (a frame of OSC bundles) and only round trips are timed.
#pragma once

#include <optional>
#include <string>

#include "base/latency_histogram.h"
#include "base/result.h"
#include "net/endpoint.h"

namespace animera::bench {

struct LatencyBenchOptions {
  size_t joints = 150;
  double rate_hz = 1000;         // frames per second, both paths together
  double seconds = 5;
  double warmup_seconds = 0.5;   // frames before this are not counted
  bool busy_poll = false;        // the server's latency mode against a busy-polling relay; the client spins too
  // VMC out instead of a subscription: our server sends each frame, retargeted onto the built-in unity
  // character, as VMC bundles to the client (a destination), and a round trip ends at the bundle holding
  // /VMC/Ext/Blend/Apply. The source is the built-in cmu skeleton (a humanoid, so bones map); the relay
  // answers with one datagram as large as that last bundle.
  bool vmc = false;
  // A running server instead of our own: its ingress; subscribers at `to_subscribers`, or ingress port + 1.
  std::optional<net::Endpoint> to;
  std::optional<net::Endpoint> to_subscribers;
  std::string svg_path;          // a plot of both distributions, when set
  // A second server of ours, with its pose board on and the web viewer serving it to one connected page
  // that reads every message, in the same run: frames go in turn to the server without a viewer, the
  // server with one, and the relay. Blocking mode, our own server, native output only.
  bool viewer = false;
};

struct PathLatency {
  LatencyHistogram round_trip;
  uint64_t sent = 0, lost = 0;
};

struct LatencyReport {
  LatencyBenchOptions options;
  PathLatency server, raw;
  PathLatency with_viewer;                 // options.viewer: the server with a viewer and a page
  LatencyHistogram with_viewer_stage;      // its server stage
  uint64_t viewer_ticks = 0, viewer_frames_sent = 0, viewer_frames_skipped = 0, page_bytes = 0;
  LatencyHistogram network_in, server_stage, network_out;  // the server path's stages
  LatencyHistogram jitter;        // |output interval - input interval| between consecutive server frames
  size_t request_bytes = 0, reply_bytes = 0;
};

Result<LatencyReport> RunLatencyBench(const LatencyBenchOptions& options);

// A table for people, then, as the last line, one JSON object with every figure.
std::string FormatLatencyReport(const LatencyReport& report);
Status WriteLatencySvg(const std::string& path, const LatencyReport& report);

}  // namespace animera::bench
