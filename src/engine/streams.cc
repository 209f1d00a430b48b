// SPDX-License-Identifier: MIT
#include "engine/streams.h"

#include <algorithm>

namespace animera::engine {

Stream& StreamTable::Create(std::string_view name, uint64_t now_ns) {
  auto stream = std::make_unique<Stream>();
  stream->name = std::string(name);
  stream->outputs.reserve(16);
  stream->last_heard_ns = now_ns;
  Stream& s = *stream;
  streams_.emplace(s.name, std::move(stream));
  return s;
}

void StreamTable::Erase(Stream& stream) {
  streams_.erase(streams_.find(stream.name));
  ++version_;
}

bool StreamTable::MayTakeOver(Stream& stream, const net::Endpoint& from, uint64_t now_ns) {
  const bool silent = now_ns - stream.last_heard_ns > uint64_t{config_.stream_timeout_ms} * 1'000'000;
  const bool may_take_over = !config_.takeover.empty() && net::Allowed(config_.takeover, from);
  if (stream.bound && !silent && !may_take_over) return false;
  stream.bound = true;
  return true;
}

void StreamTable::SetSkeleton(Stream& stream, std::shared_ptr<const Skeleton> skeleton) {
  stream.skeleton = std::move(skeleton);
  stream.earlier_gaps += stream.sequence.gaps();
  stream.earlier_restarts += stream.sequence.restarts();
  stream.sequence.Reset();
  if (board_ != nullptr) {
    stream.track = std::make_shared<PoseTrack>(stream.skeleton->size());
    ++version_;
  }
}

void StreamTable::MarkStale(uint64_t now_ns) {
  const uint64_t timeout = uint64_t{config_.stream_timeout_ms} * 1'000'000;
  for (auto& [name, s] : streams_) {
    if (!s->stale && now_ns - s->last_frame_ns > timeout) s->stale = true;
  }
}

bool StreamTable::Configured(const std::string& name) const {
  if (config_.stream_skeletons.count(name) != 0) return true;
  return std::any_of(config_.destinations.begin(), config_.destinations.end(), [&](const Destination& d) { return d.stream == name; });
}

}  // namespace animera::engine
