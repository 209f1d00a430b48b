// SPDX-License-Identifier: MIT
//
// The engine: datagrams in, retargeted frames out, in no protocol's terms, without sockets or an event
// loop. An ingress decoder (protocols/ingress.h) turns each datagram into poses, announcements and
// control requests; each output's egress encoder (protocols/egress.h) turns its retargeted frames into
// datagrams, which go out through the call's outbox (engine/outbox.h). The shell (server/server.h) feeds
// the engine what recvmmsg returned, with the decoder of the socket it came from; tests feed it directly.
//
// Frame path (OnPose): check the pose against its stream's skeleton and sequence, keep only the newest
// pose per stream in the batch (a pose its decoder completed late goes at once), run each ready output's
// kernel straight into its encoder's slot (or onto its delivery's timeline, sampled from there into the
// slot), and list the datagrams in the outbox. In steady state this allocates nothing, throws nothing and takes no
// locks. Every call sends what it listed before it returns.
//
// The rest is in rooms of its own: streams (engine/streams.h), outputs and their builds
// (engine/outputs.h), subscriptions (engine/subscriptions.h), admission (engine/admission.h), answers
// and stats (engine/answers.h), destinations and reconfiguration (engine/destinations.h). Retarget
// builds run off the loop: the engine hands a RetargetBuild to the shell's build queue and takes it
// back, finished, in CompleteBuild.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "engine/admission.h"
#include "engine/answers.h"
#include "engine/engine_config.h"
#include "engine/outbox.h"
#include "engine/outputs.h"
#include "engine/pose_board.h"
#include "engine/streams.h"
#include "engine/subscriptions.h"
#include "protocols/ingress.h"

namespace animera::engine {

class Engine : private IngressSink {
 public:
  using BuildQueue = OutputTable::BuildQueue;

  // `queue` receives builds; it must eventually hand each back to CompleteBuild on the loop thread.
  // `board`, when given (it must outlive the engine), receives every source and target pose as it is
  // published and, at each Tick after a change, what the streams and outputs are.
  Engine(EngineConfig config, BuildQueue queue, uint64_t now_ns, PoseBoard* board = nullptr);
  ~Engine();

  // One receive batch from one socket, read by that socket's decoder. `now_ns` times control requests.
  // `wall_minus_local_ns`: CLOCK_REALTIME minus CLOCK_MONOTONIC now, for the timecode of an arrival.
  void OnDatagrams(std::span<Datagram> batch, IngressDecoder& decoder, uint64_t now_ns, Outbox& out, int64_t wall_minus_local_ns = 0);
  // Expiry and stale streams; call every few tens of milliseconds.
  void Tick(uint64_t now_ns, Outbox& out);
  // Outputs with a clock delivery send the pose of their timeline at `now_ns` when a tick of theirs is
  // due (a tick missed because the loop was late is skipped, not sent in a burst). Frame path.
  // `wall_minus_local_ns`: CLOCK_REALTIME minus CLOCK_MONOTONIC now, for clocks aligned to the wall clock.
  void OnClock(uint64_t now_ns, Outbox& out, int64_t wall_minus_local_ns = 0);
  // When OnClock next has something to send (CLOCK_MONOTONIC ns); 0: no clock delivery is running. A
  // clock output that has not ticked yet is due at once.
  uint64_t NextClockDeadline() const;
  void CompleteBuild(std::unique_ptr<RetargetBuild> build, Outbox& out);
  // Replaces characters, stream skeletons, destinations and settings. What is unchanged keeps running:
  // no rebuild, no new subscription.
  void Reconfigure(EngineConfig config, uint64_t now_ns, Outbox& out);

  // A datagram the shell refused before any decoder saw it (a bad shared-key tag): counted as received
  // and dropped for `reason`.
  void CountRejected(DropReason reason) {
    ++stats_.datagrams_in;
    Drop(reason);
  }

  const EngineStats& stats() const { return stats_; }
  // `sends`: the counts of the outbox the engine's calls are given.
  StatsInfo Snapshot(uint64_t now_ns, const SendCounts& sends) const;
  size_t subscriber_count() const { return subscriptions_.size(); }
  size_t output_count() const { return outputs_.size(); }
  const EngineConfig& config() const { return config_; }

 private:
  // IngressSink
  void OnPose(SourcePose& pose, const Datagram& from) override;
  void OnSkeleton(const SkeletonAnnouncement& announcement, const Datagram& from) override;
  void OnControl(const ControlRequest& request, const Datagram& from) override;
  void OnDrop(DropReason reason) override { Drop(reason); }

  void Publish(Stream& stream);
  // The slot the output's next frame goes into (its waiting frames sent first when every slot waits).
  size_t TakeSlot(Output& output);
  // The kernel from `source` into `target`, then the output's contacts pass if it has one (its state
  // reset when the stream's source has restarted since); `time_ns` is the pose's instant on the
  // source's clock. The target root's translation is returned.
  Vec3 Retarget(Output& output, std::span<const Quat> source, Vec3 source_root, uint64_t time_ns, std::span<Quat> target);
  // The pose the output's delivery asks for at `now_ns`, sampled from its timeline into its next slot
  // and sent; `stamps` are the newest frame's, given the sample's instant.
  void SendSampled(Output& output, uint64_t now_ns, FrameStamps stamps, uint64_t receive_ns, bool observed);
  // Encodes `slot` (its rotations written) and lists its datagrams for every recipient; `receive_ns` is
  // what the server latency stage counts from. `observed`: the frame is also written to the pose board.
  void Send(Output& output, size_t slot, const FrameStamps& stamps, Vec3 root, uint64_t receive_ns, bool observed);
  void Challenge(const ControlRequest& request, const Datagram& from, bool count_drop);
  void AnswerStats(const ControlRequest& request, const Datagram& from);
  // The stream named so, made (with its destinations and waiting subscriptions) when there is none.
  Stream& StreamNamed(std::string_view name);
  void SetSkeleton(Stream& stream, std::shared_ptr<const Skeleton> skeleton);
  // A client subscribes to the stream (configured destinations aside).
  static bool Listened(const Stream& stream);
  // A host in allow takeover.
  bool Trusted(const net::Endpoint& from) const;
  // With the stream table full: the stream a new one may take the place of, or null. `preferred`: the
  // newcomer is a stream a client waits for, or comes keyed or from a host in allow takeover.
  Stream* Replaceable(bool preferred);
  // The stream and its recipients removed.
  void Forget(Stream& stream);
  // Subscribes every configured destination not marked as already running.
  void AddDestinations(const std::vector<bool>& running);
  // Sends what the call listed and frees what no frame points into any more.
  void Finish();
  void PublishScene();
  void Drop(DropReason reason) { ++stats_.drops[static_cast<size_t>(reason)]; }
  // With a timecode configured: the timecode of an instant of the wall clock (ns since the epoch), and
  // the one a pose arriving now carries (its source's, else its arrival's on the wall clock).
  std::optional<timing::Timecode> WallTimecode(uint64_t wall_ns) const;
  std::optional<timing::Timecode> PoseTimecode(const SourcePose& pose) const;

  EngineConfig config_;
  uint64_t started_ns_;
  uint64_t now_ns_ = 0;   // of the call being handled
  int64_t wall_minus_local_ns_ = 0;  // of the call being handled
  Outbox* out_ = nullptr;  // the outbox of the call being handled
  PoseBoard* board_;
  StreamTable streams_;
  OutputTable outputs_;
  Admission admission_;
  Subscriptions subscriptions_;
  std::vector<Stream*> touched_;  // streams with a new pose in the current batch
  std::vector<uint8_t> challenge_;  // a challenge's bytes, reused: token renewals are steady traffic
  EngineStats stats_;
  uint64_t published_version_ = 0;  // of the streams and outputs the board's scene shows
};

}  // namespace animera::engine
