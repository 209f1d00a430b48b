// SPDX-License-Identifier: MIT
//
// The server's logic without sockets or an event loop: datagrams in, datagrams out, in no protocol's
// terms. An ingress decoder (protocols/ingress.h) turns each datagram into poses, announcements and
// control requests; an egress encoder (protocols/egress.h) turns each retargeted frame into datagrams.
// The shell (server/server.h) feeds the engine what recvmmsg returned, with the decoder of the socket
// it came from, and sends what the engine leaves in outgoing(); tests feed it directly.
//
// Outputs. Subscriptions and destinations that ask for the same stream, character, map, options and
// format share one output: one retarget build, one kernel run and one encoding per source frame, the
// same bytes sent to each address.
//
// Frame path (OnPose): check the pose against its stream's skeleton and sequence, keep only the newest
// pose per stream in the batch, run each ready output's kernel straight into its encoder's slot, and
// list the datagrams for sending. In steady state this allocates nothing, throws nothing and takes no
// locks.
//
// Everything else (announcements, subscriptions, stats requests, expiry) is control traffic and may
// allocate. Retarget builds run off the loop: the engine hands a RetargetBuild to the shell's build
// queue and takes it back, finished, in CompleteBuild.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "base/latency_histogram.h"
#include "engine/address_tokens.h"
#include "engine/engine_config.h"
#include "engine/pose_board.h"
#include "net/endpoint.h"
#include "protocols/control.h"
#include "protocols/drop_reason.h"
#include "protocols/egress.h"
#include "protocols/ingress.h"
#include "protocols/sequence.h"
#include "rig/retarget_builder.h"
#include "timing/delivery.h"

namespace animera::engine {

// Outbound::socket of a destination's datagrams: the shell sends them from a socket of its own that can
// reach any interface, whatever the subscriber sockets are bound to.
inline constexpr uint8_t kDestinationSocket = 0xFF;

// A datagram to send from the subscriber socket `socket` (or kDestinationSocket). The bytes live in the
// engine (an output's encoder or the reply buffer) until FinishSend.
struct Outbound {
  std::span<const uint8_t> bytes;
  const net::Endpoint* to = nullptr;
  uint8_t socket = 0;
  bool is_frame = false;    // part of a retargeted frame
  bool ends_frame = false;  // the last datagram of that frame for this address
  uint64_t receive_ns = 0;  // is_frame: when the source frame arrived
  bool native = true;       // in the native protocol (replies always are), which a shared key tags
};

// What one output computes: a stream's frames retargeted onto a character and encoded in a format.
struct OutputSpec {
  std::shared_ptr<const Skeleton> target;
  std::string joint_map;  // map file text, or
  std::string preset;     // family ids; neither: automatic
  bool align_rest_pose = true;
  float root_scale = 0.0f;  // 0: hip height ratio
  std::optional<AxisConvention> target_axes;
  OutputFormat format = OutputFormat::kNative;
  timing::Delivery delivery;  // latest: each frame as it comes; else through a timing::Timeline
};
bool SameOutput(const OutputSpec& a, const OutputSpec& b);

// An output's retarget and encoder, built off the loop: inputs copied in, Run() anywhere, the result
// read back on the loop.
struct RetargetBuild {
  uint64_t output_id = 0;
  uint32_t generation = 0;
  std::shared_ptr<const Skeleton> source;
  OutputSpec spec;
  std::string stream;
  std::string where;  // names the output in messages
  size_t slots = 1;
  uint64_t time_origin_ns = 0;
  Result<Retarget> result = MakeError("not built");
  std::unique_ptr<EgressEncoder> encoder;
  void Run();
};

struct EngineStats {
  uint64_t datagrams_in = 0, frames_in = 0, frames_out = 0;
  uint64_t kernel_runs = 0;     // one per output per source frame, however many addresses it goes to
  DropCounts drops{};
  LatencyHistogram server;      // receive -> send, per frame sent to an address
  LatencyHistogram network_in;  // source send -> server receive (same host clock)
  LatencyHistogram capture;     // source capture -> source send
};

class Engine : private IngressSink {
 public:
  using BuildQueue = std::function<void(std::unique_ptr<RetargetBuild>)>;

  // `queue` receives builds; it must eventually hand each back to CompleteBuild on the loop thread.
  // `board`, when given (it must outlive the engine), receives every source and target pose as it is
  // published and, at each Tick after a change, what the streams and outputs are.
  Engine(EngineConfig config, BuildQueue queue, uint64_t now_ns, PoseBoard* board = nullptr);
  ~Engine();

  // One receive batch from one socket, read by that socket's decoder. `now_ns` times control requests.
  void OnDatagrams(std::span<Datagram> batch, IngressDecoder& decoder, uint64_t now_ns);
  // Expiry and stale streams; call every few tens of milliseconds.
  void Tick(uint64_t now_ns);
  // Outputs with a clock delivery send the pose of their timeline at `now_ns` when a tick of theirs is
  // due (a tick missed because the loop was late is skipped, not sent in a burst). Frame path: no
  // allocation, no lock.
  void OnClock(uint64_t now_ns);
  // When OnClock next has something to send (CLOCK_MONOTONIC ns); 0: no clock delivery is running. A
  // clock output that has not ticked yet is due at once.
  uint64_t NextClockDeadline() const;
  void CompleteBuild(std::unique_ptr<RetargetBuild> build);
  // Replaces characters, stream skeletons, destinations and settings. What is unchanged keeps running:
  // no rebuild, no new subscription.
  void Reconfigure(EngineConfig config, uint64_t now_ns);

  // Call order: after each OnDatagrams, Tick, CompleteBuild or Reconfigure, send outgoing() and call
  // FinishSend before calling in again (the engine frees what a finished send no longer needs).
  std::span<const Outbound> outgoing() const { return outgoing_; }
  // Just before the send call: every frame waiting to go carries this send time (and is timed by it).
  void StampSendTime(uint64_t now_ns);
  // `sent[i]`: whether the socket took outgoing()[i]. Records latency for frames sent whole and counts
  // the rest as send failures; then forgets them.
  void FinishSend(std::span<const char> sent);
  // Called in the middle of OnDatagrams when outgoing() or an output's frame slots are full: the shell
  // sends outgoing() and calls FinishSend, as after any call.
  void SetFlush(std::function<void()> flush) { flush_ = std::move(flush); }

  // A datagram the shell refused before any decoder saw it (a bad shared-key tag): counted as received
  // and dropped for `reason`.
  void CountRejected(DropReason reason) {
    ++stats_.datagrams_in;
    Drop(reason);
  }

  const EngineStats& stats() const { return stats_; }
  StatsInfo Snapshot(uint64_t now_ns) const;
  size_t subscriber_count() const;
  size_t output_count() const;
  const EngineConfig& config() const { return config_; }

 private:
  struct Stream;
  struct Output;
  struct Subscription;
  struct StringHash {
    using is_transparent = void;
    size_t operator()(std::string_view s) const { return std::hash<std::string_view>()(s); }
  };

  // IngressSink
  void OnPose(SourcePose& pose, const Datagram& from) override;
  void OnSkeleton(const SkeletonAnnouncement& announcement, const Datagram& from) override;
  void OnControl(const ControlRequest& request, const Datagram& from) override;
  void OnDrop(DropReason reason) override { Drop(reason); }

  void Publish(Stream& stream);
  // Runs the kernel from `source` into the output's next slot and lists its datagrams for every
  // recipient; `receive_ns` is what the server latency stage counts from. `observed`: the frame is also
  // written to the pose board (at most once per board interval).
  void Emit(Output& output, std::span<const Quat> source, Vec3 source_root, const FrameStamps& stamps, uint64_t receive_ns,
            bool observed);
  void PushFrame(Output& output, size_t slot, std::span<const std::span<const uint8_t>> datagrams, const net::Endpoint& to,
                 uint8_t socket, uint64_t receive_ns);
  void Flush(Output* current, size_t slot);
  void Serve(const ControlRequest& request, const Datagram& from);
  // Answers a request from an unproven address with a Challenge, when that is small enough and the
  // host's request budget allows (the address may be forged: this is all a forger can make us send).
  void Challenge(const ControlRequest& request, const Datagram& from, bool count_drop);
  void OnSubscribe(const ControlRequest& request, const Datagram& from);
  void OnStatsRequest(const ControlRequest& request, const Datagram& from);
  Stream& StreamNamed(std::string_view name);
  // May `from` speak for the stream? Its own host may; another only once the stream is silent for
  // stream_timeout_ms, or when listed in `takeover`. Binds the stream to `from` when it may.
  bool Claim(Stream& stream, const net::Endpoint& from);
  bool Configured(const std::string& stream) const;
  void Forget(Stream& stream);
  void SetSkeleton(Stream& stream, std::shared_ptr<const Skeleton> skeleton);
  // The stream's output for `spec`, made (and its build started) when there is none; `requester`, the
  // subscriber whose request made it, counts its build against its host (none for destinations).
  Output& OutputFor(Stream& stream, OutputSpec spec, const net::Endpoint& requester = {});
  // Why a new output for `spec` would pass max_output_joints, or empty when it would not or shares one.
  std::string OverBudget(const Stream& stream, const OutputSpec& spec) const;
  std::string BuildsBusy(const net::Endpoint& host) const;  // max_builds_per_host reached: why
  void Attach(Subscription& s, Output& output);
  void Detach(Subscription& s);
  void StartBuild(Output& output);
  // Both false when the answer does not fit a datagram: an Error ack saying so went instead.
  bool Acknowledge(const Subscription& s);
  bool SendAck(const Subscription& s, AckStatus status, const std::string& message);
  void Reply(const net::Endpoint& to, uint8_t socket, std::vector<uint8_t> bytes);
  void Remove(Subscription& s);
  void Drop(DropReason reason) { ++stats_.drops[static_cast<size_t>(reason)]; }
  bool AllowRequest(const net::Endpoint& from, uint64_t now_ns);
  // The largest answer: one datagram, less what the shell appends to it.
  size_t MaxReply() const { return kMaxDatagram - std::min(config_.datagram_trailer, kMaxDatagram / 2); }
  // Subscribes every configured destination not marked as already running.
  void AddDestinations(uint64_t now_ns, const std::vector<bool>& running);
  void AddDestination(size_t index, Stream& stream, uint64_t now_ns);
  void PublishScene();

  EngineConfig config_;
  BuildQueue queue_;
  std::function<void()> flush_;
  uint64_t started_ns_;
  uint64_t now_ns_ = 0;  // of the batch being handled (control requests)
  uint64_t next_id_ = 1;
  uint32_t next_generation_ = 1;
  std::unordered_map<std::string, std::unique_ptr<Stream>, StringHash, std::equal_to<>> streams_;
  std::unordered_map<uint64_t, std::unique_ptr<Output>> outputs_;
  std::unordered_map<uint64_t, std::unique_ptr<Subscription>> subscriptions_;
  // (address, stream) -> subscription id, looked up without building a key (heartbeats do not allocate).
  struct SubscriptionKey {
    net::Endpoint address;
    std::string stream;
  };
  struct KeyView {
    const net::Endpoint& address;
    std::string_view stream;
  };
  struct KeyHash {
    using is_transparent = void;
    size_t operator()(const KeyView& k) const { return k.address.Hash() * 31 + std::hash<std::string_view>()(k.stream); }
    size_t operator()(const SubscriptionKey& k) const { return (*this)(KeyView{k.address, k.stream}); }
  };
  struct KeyEqual {
    using is_transparent = void;
    template <class A, class B>
    bool operator()(const A& a, const B& b) const { return a.address == b.address && std::string_view(a.stream) == std::string_view(b.stream); }
  };
  std::unordered_map<SubscriptionKey, uint64_t, KeyHash, KeyEqual> by_key_;
  std::vector<Stream*> touched_;  // streams with a new pose in the current batch
  std::vector<Output*> clocked_;  // ready outputs with a clock delivery
  std::vector<Outbound> outgoing_;
  // Frame slots holding datagrams in outgoing_: stamped before the send, freed after it.
  struct Slot {
    Output* output;
    size_t slot;
  };
  std::vector<Slot> sending_;
  uint64_t send_ns_ = 0;   // of the last StampSendTime
  bool frame_ok_ = true;   // every datagram so far of the frame being finished was sent
  // Replies to control requests live here until sent (control traffic: allocation is fine).
  struct PendingReply {
    std::vector<uint8_t> bytes;
    net::Endpoint to;
  };
  std::vector<std::unique_ptr<PendingReply>> replies_;
  struct RequestBudget {
    uint64_t window_start_ns = 0;
    uint32_t count = 0;
  };
  std::unordered_map<net::Endpoint, RequestBudget> budgets_;
  std::unique_ptr<AddressTokens> tokens_;  // a key per server run (and per token period)
  EngineStats stats_;
  PoseBoard* board_ = nullptr;
  bool scene_changed_ = false;  // since the board's scene was last published
};

}  // namespace animera::engine
