// SPDX-License-Identifier: MIT
//
// The latency benchmark's path through a mocap system's protocol: our own server started with that
// system's listener (protocols/registry) on a free loopback port, fed by the system's emulator
// (emulators/emulator.h: its Describe() datagrams, then one Encode()d frame per round trip, the pose on
// the system's built-in character), and the benchmark's socket subscribed to the stream for TargetFrames
// onto a target character. The server stage is each TargetFrame's server send time minus its receive
// time.
//
// The stream's name is the decoder's, learnt from the server's stats (Server::LatestStats) rather than
// known per protocol: a first server, whose stats are renewed at every tick, is fed until it lists the
// stream, then replaced by the measured one, whose stats are renewed hourly as the native path's are,
// so no snapshot runs beside the measured frames. The decoder sees the same sender (the same socket)
// on both, so it names the stream alike.
//
// A round trip ends at the TargetFrame carrying the frame's sequence as the decoder numbers it. A
// decoder's sequence goes up by one per frame (protocols/ingress.h, SourcePose), so it is the frame's
// index plus an offset, learnt from the first answer and checked by a second; an answer arriving after
// its frame was given up then never ends the next frame's round trip, as it would if the first
// TargetFrame after the send were taken.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "base/result.h"
#include "emulators/emulator.h"
#include "latency_bench.h"
#include "latency_client.h"
#include "math/quat.h"
#include "net/endpoint.h"
#include "rig/skeleton.h"
#include "server/server.h"
#include "subscriptions.h"

namespace animera::bench {

// A system the benchmark can take frames from: its name (the listener row of the same name decodes
// it), the built-in character it streams, and its emulator.
struct LatencySource {
  std::string_view name;
  std::string_view character;
  Result<std::unique_ptr<emulators::Emulator>> (*make)(const Skeleton& character, const emulators::Actor& actor) = nullptr;
};

// Every row of emulators::EmulatorKinds(), then "vmc" (vmc_performer.h).
std::vector<LatencySource> LatencySources();
// The source named `name`; the error lists the names there are.
Result<LatencySource> FindLatencySource(std::string_view name);

class SourcePath {
 public:
  SourcePath() = default;
  SourcePath(const SourcePath&) = delete;
  SourcePath& operator=(const SourcePath&) = delete;
  ~SourcePath() { Stop(); }

  // Starts the server, learns the stream's name, subscribes onto `target` (a built-in character) and
  // learns the decoder's numbering. Fills in what `report` says of the path besides its figures.
  Status Start(const LatencySource& source, std::string_view target, SourceLatency& report);
  void Stop();

  // One frame there and back, counted in `report` unless it is null; false when no answer came within
  // the timeout.
  bool RoundTrip(SourceLatency* report);

 private:
  Status StartServer(std::string_view listener, uint32_t stats_interval_ms);
  void StopServer();
  // Encodes the next frame into datagrams_ (outside the timed span).
  void EncodeNext();
  void SendAll();
  // The name the server gives the stream the emulator sends it.
  Result<std::string> LearnStream();
  // Reads until a TargetFrame with `sequence` (null: any) is in buffer_, or the deadline passes
  // (bytes -1). Every datagram goes to the subscription's session first.
  struct Answer {
    ssize_t bytes = -1;
    uint64_t received_ns = 0;
  };
  Answer AwaitTargetFrame(const uint64_t* sequence, uint64_t deadline_ns);

  std::unique_ptr<server::Server> own_;
  std::thread thread_;
  net::Endpoint listener_, subscribers_;
  LatencyClient client_;
  Skeleton character_;
  std::unique_ptr<emulators::Emulator> emulator_;
  emulators::Datagrams datagrams_;
  std::vector<Quat> rest_, pose_;
  uint64_t index_ = 0;   // the next frame's index (emulators::Frame)
  uint64_t start_ns_ = 0;
  uint64_t offset_ = 0;  // the decoder's sequence for frame `index` is index + offset_ (mod 2^64)
  std::vector<uint8_t> buffer_ = std::vector<uint8_t>(65536);
  size_t reply_bytes_ = 0;
  Subscriptions subscription_;
};

}  // namespace animera::bench
