// SPDX-License-Identifier: MIT
//
// The server's logic without sockets or an event loop: datagrams in, datagrams out. The shell
// (server/server.h) feeds it what recvmmsg returned and sends what it leaves in outgoing(); tests feed
// it directly.
//
// Frame path (OnIngress): verify each datagram, check it against its stream's skeleton and sequence,
// keep only the newest frame per stream in the batch, retarget it for every ready subscriber straight
// into that subscriber's prebuilt TargetFrame, and list the results for sending. In steady state this
// allocates nothing, throws nothing and takes no locks.
//
// Everything else (announcements, subscriptions, stats requests, expiry) is control traffic and may
// allocate. Rig builds run off the loop: the engine hands a RigBuild to the shell's build queue and
// takes it back, finished, in CompleteBuild.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include <flatbuffers/flatbuffers.h>

#include "base/latency_histogram.h"
#include "net/endpoint.h"
#include "rig/rig_builder.h"
#include "server/config.h"
#include "wire/sequence.h"
#include "wire/drop_reason.h"
#include "wire/messages.h"

namespace animera::server {

// A received datagram as the engine sees it. Bytes are mutable: frames are renormalised in place.
struct Inbound {
  std::span<uint8_t> bytes;
  net::Endpoint from;
  uint64_t receive_ns = 0;  // CLOCK_MONOTONIC
  bool truncated = false;
  uint8_t socket = 0;       // which listening socket it came in on (replies leave from it)
};

// A datagram to send from the subscriber socket `socket`. The bytes live in the engine (a subscriber's
// builder or the reply buffer) until the next call into it.
struct Outbound {
  std::span<const uint8_t> bytes;
  const net::Endpoint* to = nullptr;
  uint8_t socket = 0;
  bool is_frame = false;  // a TargetFrame, whose send time StampSendTime fills in
};

// A rig to build off the loop: inputs copied in, Run() anywhere, the result read back on the loop.
struct RigBuild {
  uint64_t subscriber_id = 0;
  uint32_t generation = 0;
  std::shared_ptr<const Skeleton> source, target;
  wire::SubscriptionRequest request;
  std::string where;  // names the subscriber in messages
  Result<Rig> result = MakeError("not built");
  void Run();
};

struct EngineStats {
  uint64_t datagrams_in = 0, frames_in = 0, frames_out = 0;
  wire::DropCounts drops{};
  LatencyHistogram server;      // receive -> send, per frame sent
  LatencyHistogram network_in;  // source send -> server receive (same host clock)
  LatencyHistogram capture;     // source capture -> source send
};

class Engine {
 public:
  using BuildQueue = std::function<void(std::unique_ptr<RigBuild>)>;

  // `queue` receives builds; it must eventually hand each back to CompleteBuild on the loop thread.
  Engine(ServerConfig config, BuildQueue queue, uint64_t now_ns);
  ~Engine();

  // Frames and skeleton announcements from the ingress sockets.
  void OnIngress(std::span<Inbound> batch);
  // Subscriptions, heartbeats and stats requests from the subscriber sockets.
  void OnSubscriber(std::span<Inbound> batch, uint64_t now_ns);
  // Expiry and stale streams; call every few tens of milliseconds.
  void Tick(uint64_t now_ns);
  void CompleteBuild(std::unique_ptr<RigBuild> build);
  // Replaces rigs, stream skeletons, destinations and settings (not the listening addresses).
  void Reconfigure(ServerConfig config, uint64_t now_ns);

  // Call order: after each On*, Tick, CompleteBuild or Reconfigure, send outgoing() and call FinishSend
  // before calling in again (the engine frees what a finished send no longer needs).
  // What to send, in order.
  std::span<const Outbound> outgoing() const { return outgoing_; }
  // Writes the send time into every TargetFrame waiting to go, just before the send call.
  void StampSendTime(uint64_t now_ns);
  // Records latency for frames sent and counts the rest as send failures; then forgets them.
  void FinishSend(std::span<const char> sent);
  // With publish_every_frame, called in the middle of OnIngress when a builder must be reused before
  // the batch ends: the shell sends outgoing() and calls FinishSend, as after any call.
  void SetFlush(std::function<void()> flush) { flush_ = std::move(flush); }

  const EngineStats& stats() const { return stats_; }
  wire::StatsInfo Snapshot(uint64_t now_ns) const;
  size_t subscriber_count() const;
  const ServerConfig& config() const { return config_; }

 private:
  struct Stream;
  struct Subscriber;
  struct StringHash {
    using is_transparent = void;
    size_t operator()(std::string_view s) const { return std::hash<std::string_view>()(s); }
  };

  void OnSourceFrame(Inbound& d);
  void OnAnnouncement(const Inbound& d);
  void Publish(Stream& stream);
  void OnSubscription(const Inbound& d, uint64_t now_ns);
  void OnStatsRequest(const Inbound& d, uint64_t now_ns);
  Stream& StreamNamed(std::string_view name);
  void SetSkeleton(Stream& stream, std::shared_ptr<const Skeleton> skeleton);
  void StartBuild(Subscriber& s);
  void BuildFrameTemplates(Subscriber& s);
  void Reply(const Inbound& to, std::function<void(flatbuffers::FlatBufferBuilder&)> build);
  void SendAck(Subscriber& s, fb::AckStatus status, const std::string& message);
  void Remove(Subscriber& s);
  void Drop(wire::DropReason reason) { ++stats_.drops[static_cast<size_t>(reason)]; }
  // Counts the datagram in and verifies it; one that is cut short or malformed is counted as dropped.
  wire::Inspection Admit(const Inbound& d);
  bool AllowRequest(const net::Endpoint& from, uint64_t now_ns);
  void AddDestinations(uint64_t now_ns);

  ServerConfig config_;
  BuildQueue queue_;
  std::function<void()> flush_;
  uint64_t started_ns_;
  uint64_t next_subscriber_id_ = 1;
  std::unordered_map<std::string, std::unique_ptr<Stream>, StringHash, std::equal_to<>> streams_;
  std::unordered_map<uint64_t, std::unique_ptr<Subscriber>> subscribers_;
  // (address, stream) -> subscriber id, looked up without building a key (heartbeats do not allocate).
  struct SubscriberKey {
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
    size_t operator()(const SubscriberKey& k) const { return (*this)(KeyView{k.address, k.stream}); }
  };
  struct KeyEqual {
    using is_transparent = void;
    template <class A, class B>
    bool operator()(const A& a, const B& b) const { return a.address == b.address && std::string_view(a.stream) == std::string_view(b.stream); }
  };
  std::unordered_map<SubscriberKey, uint64_t, KeyHash, KeyEqual> by_key_;
  std::vector<Stream*> touched_;       // streams with a new frame in the current batch
  std::vector<Outbound> outgoing_;
  std::vector<Subscriber*> outgoing_owner_;  // per outgoing frame: whose frame slots FinishSend frees
  // Replies to control requests live here until sent (control traffic: allocation is fine).
  std::vector<std::unique_ptr<flatbuffers::FlatBufferBuilder>> replies_;
  std::vector<std::unique_ptr<net::Endpoint>> reply_to_;
  struct RequestBudget {
    uint64_t window_start_ns = 0;
    uint32_t count = 0;
  };
  std::unordered_map<net::Endpoint, RequestBudget> budgets_;
  EngineStats stats_;
};

}  // namespace animera::server
