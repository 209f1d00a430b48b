// SPDX-License-Identifier: MIT
#include "protocols/rokoko/decoder.h"

#include <algorithm>
#include <cmath>

#include "protocols/rokoko/local_rotations.h"

namespace animera::rokoko {
namespace {

constexpr std::string_view kPrefix = "rokoko:";

// The joints an actor's meta says it carries: the body with the suit, a hand's fingers with its glove.
uint64_t Required(const ActorFrame& a) {
  const auto range = [](size_t first, size_t count) { return ((uint64_t{1} << count) - 1) << first; };
  uint64_t mask = 0;
  if (a.has_body) mask |= range(0, kRokokoBodyJoints);
  if (a.has_left_glove) mask |= range(kRokokoLeftHandFirst, kRokokoHandJoints);
  if (a.has_right_glove) mask |= range(kRokokoRightHandFirst, kRokokoHandJoints);
  return mask;
}

}  // namespace

Decoder::Decoder(DecoderOptions options)
    : options_(options), reader_(options.max_actors), actors_(options.max_actors, options.actor_timeout_ns) {
  key_.reserve(kMaxStreamName);
}

std::string Decoder::Summary() const {
  std::string out;
  for (const auto& slot : actors_.slots()) {
    const Actor& a = slot->state;
    out += "rokoko actor " + slot->key + ": stream " + a.stream + " from " + a.from.ToString() + ", " + std::to_string(a.frames) +
           " frames, " + std::to_string(a.restarts) + " restarts\n";
  }
  return out;
}

void Decoder::Decode(Datagram& d, IngressSink& sink) {
  if (d.truncated) return sink.OnDrop(DropReason::kTooLarge);
  if (d.bytes.empty()) return sink.OnDrop(DropReason::kEmpty);
  PaddedText text;
  if (const DropReason r = payload_.Read(d.bytes, text); r != DropReason::kNone) return sink.OnDrop(r);
  SceneFrame scene;
  if (const DropReason r = reader_.Read(text, scene); r != DropReason::kNone) return sink.OnDrop(r);
  for (size_t i = 0; i < scene.props; ++i) sink.OnDrop(DropReason::kRokokoProp);
  for (size_t i = scene.actors.size(); i < scene.actors_sent; ++i) sink.OnDrop(DropReason::kSourceSenders);
  for (size_t i = 0; i < scene.actors.size(); ++i) {
    const ActorFrame& a = scene.actors[i];
    if (a.has_face) sink.OnDrop(DropReason::kRokokoFace);
    // One frame per actor: a name given again in the same scene is dropped, its first entry used.
    const bool again = std::any_of(scene.actors.begin(), scene.actors.begin() + static_cast<long>(i),
                                   [&](const ActorFrame& earlier) { return earlier.name == a.name; });
    if (again) {
      sink.OnDrop(DropReason::kDuplicate);
      continue;
    }
    OnActor(a, scene, d, sink);
  }
}

void Decoder::OnActor(const ActorFrame& a, const SceneFrame& scene, const Datagram& d, IngressSink& sink) {
  if (!a.has_body && !a.has_gloves && !a.has_left_glove && !a.has_right_glove) return sink.OnDrop(DropReason::kRokokoNoBody);
  const uint64_t required = Required(a);
  if (a.repeated || (a.present & required) != required) return sink.OnDrop(DropReason::kJointCountMismatch);
  if (!a.finite) return sink.OnDrop(DropReason::kNonFinite);
  if (kPrefix.size() + a.name.size() > kMaxStreamName) return sink.OnDrop(DropReason::kStreamName);
  // Into scratch first: the actor's own rotations may still be read for a pose earlier in the batch.
  if (const DropReason r = LocalRotations(RokokoSkeleton(), a.world, a.present, scratch_); r != DropReason::kNone) {
    return sink.OnDrop(r);
  }

  key_.assign(a.name);
  bool made = false;
  Actors::Slot* slot = actors_.FindOrMake(key_, d.receive_ns, made);
  if (slot == nullptr) return sink.OnDrop(DropReason::kSourceSenders);
  Actor& s = slot->state;
  if (made) {
    s.stream = std::string(kPrefix) + key_;
    s.from = d.from;
  } else if (d.from != s.from) {
    s.from = d.from;  // Studio started again, or another machine streams this profile now
    Restart(*slot);
  } else if (s.running && d.receive_ns > s.last_frame_ns + options_.actor_timeout_ns) {
    Restart(*slot);  // it went away and came back
  }

  const BodyScale scale = ScaleFor(a.hip_height, a.total_height);
  if (s.skeleton_fingerprint == 0 || !(scale == s.scale)) {
    if (s.refused && scale == s.refused_scale) return sink.OnDrop(DropReason::kBadSkeleton);
    Result<Skeleton> skeleton = ScaledSkeleton(scale);
    if (!skeleton) {
      s.refused = true;
      s.refused_scale = scale;
      return sink.OnDrop(DropReason::kBadSkeleton);
    }
    const bool changed = s.skeleton_fingerprint != 0;
    s.skeleton = std::move(*skeleton);
    s.scale = scale;
    s.skeleton_fingerprint = Fingerprint(scale);
    s.announce = true;
    if (changed) Restart(*slot);  // another skeleton: the frames that follow are a new run
  }

  if (s.running && scene.timestamp < s.timestamp) Restart(*slot);  // Studio's clock started again
  if (s.running && scene.timestamp == s.timestamp) return sink.OnDrop(DropReason::kDuplicate);
  // Studio numbers no frames: an actor's frames are counted as they come (protocols/ingress.h).
  const uint64_t sequence = s.running ? s.sequence + 1 : 0;

  if (s.announce || d.receive_ns >= s.announced_ns + options_.announce_every_ns) Announce(*slot, d, sink);
  s.rotations = scratch_;
  s.running = true;
  s.timestamp = scene.timestamp;
  s.sequence = sequence;
  s.last_frame_ns = d.receive_ns;
  ++s.frames;
  SourcePose pose;
  pose.stream = s.stream;
  pose.session = slot->session;
  pose.sequence = sequence;
  // Beyond 9e9 s (285 years) the nanoseconds would not fit: no capture time then.
  pose.capture_time_ns = scene.timestamp >= 0 && scene.timestamp < 9e9 ? static_cast<uint64_t>(std::llround(scene.timestamp * 1e9)) : 0;
  pose.receive_ns = d.receive_ns;
  pose.rotations = s.rotations;
  pose.root_position = (a.present & 1) ? a.hip_position : s.skeleton[0].offset;
  sink.OnPose(pose, d);
}

void Decoder::Restart(Actors::Slot& slot) {
  slot.session = NewSession();
  slot.state.running = false;
  slot.state.announce = true;
  ++slot.state.restarts;
}

void Decoder::Announce(Actors::Slot& slot, const Datagram& d, IngressSink& sink) {
  Actor& s = slot.state;
  s.announce = false;
  s.announced_ns = d.receive_ns;
  const SkeletonAnnouncement a{
      s.stream, slot.session, s.skeleton_fingerprint ^ slot.session,
      [](const void* context, const std::string&) -> Result<Skeleton> { return *static_cast<const Skeleton*>(context); },
      &s.skeleton};
  sink.OnSkeleton(a, d);
}

}  // namespace animera::rokoko
