// SPDX-License-Identifier: MIT
//
// `animera bench latency`: round trips through the server against round trips through a raw relay doing
// no work (raw_relay.h), interleaved frame by frame in one run so both meet the same machine. One client
// thread sends a timestamped source frame, waits for its answer, and records the round trip and, for
// the server, the stages its timestamps reveal; frames take turns between the paths (two: even frames
// to the server, odd ones to the relay; more: the order turning each round).
// With `vmc`, the server's answer is VMC (a frame of OSC bundles) and only round trips are timed.
// With `dds`, the DDS output takes its turn too (dds_path.h).
// With `sources`, each mocap system named takes its turn too, through a server of its own
// (source_path.h), so each protocol's server stage is measured beside our own protocol's in one run.
//
// The paths, each a room of its own: server_path.h (our protocol in), relay_path.h (the floor),
// source_path.h (a mocap system's protocol in), dds_path.h (DDS out), latency_client.h (the client socket they share).
#pragma once

#include <optional>
#include <string>
#include <vector>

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
  // With `viewer`: character files (glTF, GLB, VRM) the page draws as skinned meshes. Both servers get
  // each as a character and a destination of the stream (sent to a socket nobody reads), so the viewer
  // is still all that differs; the source is then the built-in cmu skeleton and the subscription's
  // target humanik (humanoids, so the characters' bones map and move).
  std::vector<std::string> viewer_characters;
  // With `viewer`: print the viewer's URL on stderr and measure only after a line arrives on stdin, so
  // a browser page can be opened on it and load first (bench/latency_viewer_page.py). Until then
  // frames go to both servers, uncounted.
  bool viewer_hold = false;
  // Mocap systems as sources (`--source mocopi,vmc`): a row of emulators::EmulatorKinds(), or "vmc" (a
  // VMC performer). Each gets a server of ours with that system's listener, fed by its emulator, and a
  // subscription onto the built-in humanik character; its frames take turns with the other paths'.
  // Blocking mode and our own servers only.
  std::vector<std::string> sources;
  // Contacts on beside off in the same run: the server path and a second server of ours whose
  // subscription asks `contacts on` (docs/contacts.md), frames in turn. Both retarget the built-in cmu
  // skeleton onto the built-in humanik (humanoids, so the legs map). Blocking mode, our own servers,
  // native output only.
  bool contacts = false;
  // The native subscription against the DDS output (dds_path.h) in the same run: a second server of
  // ours publishes each frame on a DDS topic, read by a client::DdsReader here; frames take turns with
  // the other paths'. Blocking mode, our own servers, native output only.
  bool dds = false;
};

struct PathLatency {
  LatencyHistogram round_trip;
  uint64_t sent = 0, lost = 0;
};

// One mocap system's path (LatencyBenchOptions::sources).
struct SourceLatency {
  std::string system;     // the source's name, as given
  std::string character;  // the built-in character the system streams
  std::string stream;     // the decoder's name for the stream, from the server's stats
  std::string target;     // the character the subscription retargets onto
  size_t joints = 0, target_joints = 0;
  size_t datagrams = 0, request_bytes = 0;  // per frame, as the emulator sends it
  size_t reply_bytes = 0;                   // the TargetFrame's
  PathLatency path;
  LatencyHistogram network_in, server_stage, network_out;  // from the TargetFrames' timestamps
};

struct LatencyReport {
  LatencyBenchOptions options;
  PathLatency server, raw;
  PathLatency with_viewer;                 // options.viewer: the server with a viewer and a page
  LatencyHistogram with_viewer_stage;      // its server stage
  PathLatency with_contacts;               // options.contacts: the server with contacts on
  LatencyHistogram with_contacts_stage;    // its server stage
  uint64_t viewer_ticks = 0, viewer_frames_sent = 0, viewer_frames_skipped = 0, page_bytes = 0;
  LatencyHistogram network_in, server_stage, network_out;  // the server path's stages
  LatencyHistogram jitter;        // |output interval - input interval| between consecutive server frames
  size_t request_bytes = 0, reply_bytes = 0;
  std::vector<SourceLatency> sources;  // in the order of options.sources
  PathLatency dds;                     // options.dds: the DDS output's round trips
  LatencyHistogram dds_stage, dds_out;  // its server stage, and hand-off to the sample's arrival
};

Result<LatencyReport> RunLatencyBench(const LatencyBenchOptions& options);

// A table for people, then, as the last line, one JSON object with every figure.
std::string FormatLatencyReport(const LatencyReport& report);
Status WriteLatencySvg(const std::string& path, const LatencyReport& report);

}  // namespace animera::bench
