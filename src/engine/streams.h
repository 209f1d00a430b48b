// SPDX-License-Identifier: MIT
//
// The stream table: each source stream's skeleton, sequence and liveness, and the sender (address and
// port) it belongs to (source binding). What is retargeted from a stream is in its outputs (engine/outputs.h).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "engine/engine_config.h"
#include "engine/pose_board.h"
#include "net/endpoint.h"
#include "protocols/ingress.h"
#include "protocols/sequence.h"

namespace animera::engine {

struct Output;

struct Stream {
  std::string name;
  std::shared_ptr<const Skeleton> skeleton;  // null: poses are dropped until one is known
  bool announced = false;                    // from the source (else from the configuration)
  uint64_t announcement_fingerprint = 0;     // of the last announcement, to skip repeats cheaply
  SequenceTracker sequence;
  uint64_t earlier_gaps = 0, earlier_restarts = 0;  // from before the tracker was last reset
  uint64_t frames = 0;
  uint64_t last_frame_ns = 0;
  bool stale = true;
  std::vector<Output*> outputs;
  // The sender it belongs to (source binding): set by the announcement that made it, or by the first
  // frame of a configured stream; `last_heard_ns` is when that sender last sent a frame or announcement.
  net::Endpoint source;
  bool bound = false;
  bool proven = false;  // made by a datagram with a good shared-key tag, or by a host in allow takeover
  uint64_t last_heard_ns = 0;
  // The newest pose of the current batch, published after the batch.
  SourcePose pending;
  bool has_pending = false;
  std::shared_ptr<PoseTrack> track;  // with a pose board: the newest pose, for observers
  uint64_t next_observed_ns = 0;     // poses arriving before this are not written to the board

  uint64_t gaps() const { return earlier_gaps + sequence.gaps(); }
  uint64_t restarts() const { return earlier_restarts + sequence.restarts(); }
};

class StreamTable {
 public:
  // `config` is the engine's, read as it is at each call; `board` may be null.
  StreamTable(const EngineConfig& config, PoseBoard* board) : config_(config), board_(board) {}

  // Frame path: inline, allocation-free.
  Stream* Find(std::string_view name) {
    auto it = streams_.find(name);
    return it == streams_.end() ? nullptr : it->second.get();
  }
  // A new stream (no stream of that name may exist), last heard at `now_ns`.
  Stream& Create(std::string_view name, uint64_t now_ns);
  void Erase(Stream& stream);

  // May `from` speak for the stream? Its own sender (address and port) may; any other, another port of
  // the same host included, only once the stream is silent for stream_timeout_ms, or when listed in
  // `takeover`: a forged frame from the owner's address on another port is not the owner. Binds the
  // stream to `from` when it may. Frame path: inline for the owner's frames.
  bool Claim(Stream& stream, const net::Endpoint& from, uint64_t now_ns) {
    if (!(stream.bound && stream.source == from) && !MayTakeOver(stream, from, now_ns)) return false;
    stream.source = from;
    stream.last_heard_ns = now_ns;
    return true;
  }
  // A new skeleton is a new sequence of frames; its outputs must be rebuilt (the caller's job).
  void SetSkeleton(Stream& stream, std::shared_ptr<const Skeleton> skeleton);
  // Marks streams with no frame for stream_timeout_ms stale.
  void MarkStale(uint64_t now_ns);
  // A stream listed in the configuration (a skeleton or a destination names it) is never forgotten.
  bool Configured(const std::string& name) const;

  size_t size() const { return streams_.size(); }
  // Every stream, in no particular order (`visit` must not add or erase streams). Allocation-free.
  template <class Visit>
  void ForEach(Visit&& visit) {
    for (auto& [name, s] : streams_) visit(*s);
  }
  template <class Visit>
  void ForEach(Visit&& visit) const {
    for (const auto& [name, s] : streams_) visit(static_cast<const Stream&>(*s));
  }
  // Changes observers would see (skeletons, streams gone): increases with each.
  uint64_t version() const { return version_; }

 private:
  struct NameHash {
    using is_transparent = void;
    size_t operator()(std::string_view s) const { return std::hash<std::string_view>()(s); }
  };

  // Another host, or a first one: binds the stream when it may have it.
  bool MayTakeOver(Stream& stream, const net::Endpoint& from, uint64_t now_ns);

  const EngineConfig& config_;
  PoseBoard* board_;
  std::unordered_map<std::string, std::unique_ptr<Stream>, NameHash, std::equal_to<>> streams_;
  uint64_t version_ = 0;
};

}  // namespace animera::engine
