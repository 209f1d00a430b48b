// SPDX-License-Identifier: MIT
#include "engine/engine.h"

#include <algorithm>
#include <cmath>

#include "engine/destinations.h"
#include "kernel/retarget_job.h"

namespace animera::engine {
namespace {

// The pose's one-way delay from its send time, or -1 when it has none worth the name: a send time more
// than a second before arrival is not the network's doing (a clock of another host, or a recording
// replayed with the times it was made at).
int64_t NetworkTransit(const SourcePose& pose) {
  constexpr uint64_t kMostNetworkLatencyNs = 1'000'000'000;
  if (pose.send_time_ns == 0 || pose.send_time_ns > pose.receive_ns || pose.receive_ns - pose.send_time_ns > kMostNetworkLatencyNs) {
    return -1;
  }
  return static_cast<int64_t>(pose.receive_ns - pose.send_time_ns);
}

// How old the pose was when it arrived, where its send time shows the clocks agree (capture and send
// times are on the source's one clock); -1 otherwise. What predict auto adds to a frame's age.
int64_t ArrivalAge(const SourcePose& pose) {
  if (NetworkTransit(pose) < 0 || pose.capture_time_ns == 0 || pose.capture_time_ns > pose.send_time_ns) return -1;
  return static_cast<int64_t>(pose.receive_ns - pose.capture_time_ns);
}

}  // namespace

Engine::Engine(EngineConfig config, BuildQueue queue, uint64_t now_ns, PoseBoard* board)
    : config_(std::move(config)),
      started_ns_(now_ns),
      now_ns_(now_ns),
      board_(board),
      streams_(config_, board),
      outputs_(config_, std::move(queue), now_ns, board),
      admission_(config_),
      subscriptions_(config_, streams_, outputs_, admission_) {
  touched_.reserve(64);
  for (const auto& [stream, character] : config_.stream_skeletons) SetSkeleton(StreamNamed(stream), config_.characters.at(character));
  AddDestinations({});
}

Engine::~Engine() = default;

Stream& Engine::StreamNamed(std::string_view name) {
  if (Stream* existing = streams_.Find(name)) return *existing;
  Stream& s = streams_.Create(name, now_ns_);
  if (touched_.capacity() < streams_.size()) touched_.reserve(streams_.size() * 2);
  for (size_t i = 0; i < config_.destinations.size(); ++i) {
    if (config_.destinations[i].stream == kEveryStream) AddDestination(config_, i, s, subscriptions_, now_ns_);
  }
  // Subscriptions that came before the stream (none before the first call, which brings the outbox).
  if (out_ != nullptr) subscriptions_.OnStream(s, *out_, stats_.drops);
  return s;
}

void Engine::Finish() {
  out_->Flush();
  outputs_.FreeRetired();
  out_ = nullptr;
}

// --- Frame path -------------------------------------------------------------------------------------

void Engine::OnDatagrams(std::span<Datagram> batch, IngressDecoder& decoder, uint64_t now_ns, Outbox& out, int64_t wall_minus_local_ns) {
  now_ns_ = now_ns;
  wall_minus_local_ns_ = wall_minus_local_ns;
  out_ = &out;
  touched_.clear();
  const std::vector<net::AddressRange>& allowed = decoder.serves_subscribers() ? config_.allow_subscribers : config_.allow_sources;
  for (Datagram& d : batch) {
    ++stats_.datagrams_in;
    if (!allowed.empty() && !net::Allowed(allowed, d.from)) {
      Drop(DropReason::kNotAllowed);
      continue;
    }
    decoder.Decode(d, *this);
  }
  for (Stream* s : touched_) {
    if (s->has_pending) Publish(*s);
    s->has_pending = false;
  }
  touched_.clear();
  decoder.EndBatch(*this);
  Finish();
}

void Engine::OnPose(SourcePose& pose, const Datagram& from) {
  Stream* found = streams_.Find(pose.stream);
  if (found == nullptr || found->skeleton == nullptr) return Drop(DropReason::kUnknownStream);
  Stream& stream = *found;
  if (!streams_.Claim(stream, from.from, now_ns_)) return Drop(DropReason::kForeignSource);
  if (pose.rotations.size() != stream.skeleton->size()) return Drop(DropReason::kJointCountMismatch);
  if (const DropReason r = CheckRotations(pose.rotations); r != DropReason::kNone) return Drop(r);
  const Vec3 root = pose.root_position;
  if (!std::isfinite(root.x) || !std::isfinite(root.y) || !std::isfinite(root.z)) return Drop(DropReason::kNonFinite);
  if (std::abs(root.x) > kMaxCoordinate || std::abs(root.y) > kMaxCoordinate || std::abs(root.z) > kMaxCoordinate) {
    return Drop(DropReason::kOutOfRange);
  }
  const SequenceVerdict verdict = stream.sequence.Observe(pose.session, pose.sequence);
  if (verdict.kind == SequenceVerdict::Kind::kDuplicate) return Drop(DropReason::kDuplicate);
  if (verdict.kind == SequenceVerdict::Kind::kStale) return Drop(DropReason::kStale);
  ++stats_.frames_in;
  ++stream.frames;
  stream.last_frame_ns = pose.receive_ns;
  stream.stale = false;
  if (const int64_t transit = NetworkTransit(pose); transit >= 0) stats_.network_in.Record(static_cast<uint64_t>(transit));
  if (pose.capture_time_ns != 0 && pose.capture_time_ns <= pose.send_time_ns) {
    stats_.capture.Record(pose.send_time_ns - pose.capture_time_ns);
  }
  stream.pending = pose;
  if (config_.publish_every_frame || pose.late) {
    if (stream.has_pending) {
      Drop(DropReason::kSupersededInBatch);  // the batch's older frame, never sent
      stream.has_pending = false;
    }
    Publish(stream);
    return;
  }
  if (stream.has_pending) {
    Drop(DropReason::kSupersededInBatch);  // only the newest pose of a batch goes out
  } else {
    stream.has_pending = true;
    touched_.push_back(&stream);
  }
}

void Engine::Publish(Stream& stream) {
  const SourcePose& pose = stream.pending;
  const FrameStamps stamps{pose.sequence, pose.session, pose.capture_time_ns, pose.send_time_ns, pose.receive_ns, 0, 0, PoseTimecode(pose)};
  const bool observed = stream.track && pose.receive_ns >= stream.next_observed_ns;
  if (observed) {
    stream.track->Write(pose.rotations, pose.root_position);
    stream.next_observed_ns = pose.receive_ns + board_->interval_ns();
  }
  // The pose's own instant on the source's clock, which the offline retarget reproduces from frame times.
  const uint64_t at = pose.capture_time_ns != 0 ? pose.capture_time_ns : pose.receive_ns;
  const int64_t arrival_age = ArrivalAge(pose);  // the same for every output's timeline
  bool missed = false;  // by an output whose retarget is still building
  for (Output* o : stream.outputs) {
    if (!o->live()) {
      missed = missed || (o->state == Output::State::kBuilding && !o->recipients.empty());
      continue;
    }
    if (o->timeline == nullptr) {
      const size_t slot = TakeSlot(*o);
      const Vec3 root = Retarget(*o, pose.rotations, pose.root_position, at, o->slots[slot].rotations);
      Send(*o, slot, stamps, root, pose.receive_ns, observed);
      continue;
    }
    // The timeline holds the retargeted frames, so what it interpolates, continues and smooths is the
    // target's pose: a joint driven by a product of source joints moves as the product does.
    const Vec3 root = Retarget(*o, pose.rotations, pose.root_position, at, o->retargeted);
    const timing::TimedFrame frame{pose.session, pose.sequence, static_cast<int64_t>(pose.capture_time_ns),
                                   static_cast<int64_t>(pose.receive_ns), o->retargeted, root, arrival_age};
    if (!o->timeline->Add(frame)) continue;  // not newer on the source's clock
    o->newest = stamps;
    if (o->spec.delivery.mode == timing::DeliveryMode::kClock) continue;  // sent by OnClock
    SendSampled(*o, pose.receive_ns, stamps, pose.receive_ns, observed);
  }
  if (missed) Drop(DropReason::kRetargetBuilding);
}

void Engine::OnClock(uint64_t now_ns, Outbox& out, int64_t wall_minus_local_ns) {
  now_ns_ = now_ns;
  wall_minus_local_ns_ = wall_minus_local_ns;
  out_ = &out;
  for (Output* o : outputs_.clocked()) {
    if (!o->live() || o->stream->stale || now_ns < o->next_tick_ns) continue;
    if (o->spec.delivery.align_realtime) {
      // The pose is the one at the grid instant, not at the wake a few microseconds after it, so
      // servers on one grid sample the same instant; the first call only finds the grid.
      const uint64_t tick = o->next_tick_ns, tick_wall = o->next_tick_wall_ns;
      o->next_tick_ns = timing::NextAlignedTick(now_ns, o->tick_ns, wall_minus_local_ns);
      // The same grid instant on the wall clock, exactly: the timecode of a tick must not depend on the
      // few nanoseconds between the two clocks' reads.
      o->next_tick_wall_ns = o->next_tick_ns + static_cast<uint64_t>(wall_minus_local_ns);
      if (tick == 0) continue;
      const bool observed = o->track && now_ns >= o->next_observed_ns;
      if (observed) o->next_observed_ns = now_ns + board_->interval_ns();
      FrameStamps stamps = o->newest;
      stamps.timecode = WallTimecode(tick_wall);
      SendSampled(*o, tick, stamps, now_ns, observed);
      continue;
    }
    o->next_tick_ns = o->next_tick_ns == 0 ? now_ns + o->tick_ns : o->next_tick_ns + o->tick_ns;
    if (o->next_tick_ns <= now_ns) o->next_tick_ns += (now_ns - o->next_tick_ns) / o->tick_ns * o->tick_ns + o->tick_ns;
    // The board gets a clock's frames at its own interval, as Publish writes the streams'.
    const bool observed = o->track && now_ns >= o->next_observed_ns;
    if (observed) o->next_observed_ns = now_ns + board_->interval_ns();
    // The server stage counts from the tick: how long the frame took to go, not how long it was meant to wait.
    FrameStamps stamps = o->newest;
    stamps.timecode = WallTimecode(now_ns + static_cast<uint64_t>(wall_minus_local_ns));
    SendSampled(*o, now_ns, stamps, now_ns, observed);
  }
  Finish();
}

uint64_t Engine::NextClockDeadline() const {
  uint64_t next = 0;
  for (const Output* o : outputs_.clocked()) {
    if (!o->live() || o->stream->stale) continue;
    const uint64_t due = o->next_tick_ns == 0 ? 1 : o->next_tick_ns;
    next = next == 0 ? due : std::min(next, due);
  }
  return next;
}

std::optional<timing::Timecode> Engine::WallTimecode(uint64_t wall_ns) const {
  if (!config_.timecode) return std::nullopt;
  return timing::FromInstant(wall_ns % timing::kDayNs, *config_.timecode);  // POSIX days are 86400 s: UTC midnight
}

std::optional<timing::Timecode> Engine::PoseTimecode(const SourcePose& pose) const {
  if (!config_.timecode) return std::nullopt;
  if (std::optional<timing::Timecode> own = timing::Conform(pose.timecode, *config_.timecode)) return own;
  return WallTimecode(pose.receive_ns + static_cast<uint64_t>(wall_minus_local_ns_));
}

size_t Engine::TakeSlot(Output& o) {
  // Every slot of this output waits to be sent (only with publish_every_frame): send them first.
  if (o.in_flight == o.slots.size()) out_->Flush();
  return o.next_slot;
}

Vec3 Engine::Retarget(Output& o, std::span<const Quat> source, Vec3 source_root, uint64_t time_ns, std::span<Quat> target) {
  const RetargetTable& table = o.retarget->table;
  Vec3 root(0.0f);
  RetargetJob{&table, source, source_root, target, table.root.target_joint >= 0 ? &root : nullptr}.Run();
  ++stats_.kernel_runs;
  if (o.contacts) {
    if (o.stream->restarts() != o.contact_restarts) {
      o.contact_restarts = o.stream->restarts();
      o.contacts->Reset();
    }
    root = o.contacts->Run(source, source_root, static_cast<int64_t>(time_ns), target, root);
  }
  return root;
}

void Engine::SendSampled(Output& o, uint64_t now_ns, FrameStamps stamps, uint64_t receive_ns, bool observed) {
  const size_t slot = TakeSlot(o);
  timing::SampledPose sampled{o.slots[slot].rotations};
  if (!o.timeline->Sample(o.spec.delivery, static_cast<int64_t>(now_ns), o.cursor, sampled)) return;
  stamps.pose_time_ns = static_cast<uint64_t>(sampled.source_time_ns);
  stamps.pose_server_time_ns = static_cast<uint64_t>(sampled.local_time_ns);
  Send(o, slot, stamps, sampled.root, receive_ns, observed);
}

void Engine::Send(Output& o, size_t slot, const FrameStamps& stamps, Vec3 root, uint64_t receive_ns, bool observed) {
  o.next_slot = slot + 1 == o.slots.size() ? 0 : slot + 1;
  const Output::SlotView& view = o.slots[slot];
  // Finite by construction: unit rotations in (checked in OnPose) through unit sandwiches stay unit,
  // and the root out is at most kMaxRootScale * (kMaxJoints + 1) * kMaxCoordinate times a unit ratio
  // (offsets and root positions are bounded by kMaxCoordinate), about 1e15, far inside float. A
  // timeline's samples are unit rotations, and roots between or a bounded step past such ones.
  o.encoder->Encode(slot, stamps, root);
  if (observed && o.track) o.track->Write(view.rotations, root);
  if (observed && o.contact_track && o.contacts) o.contact_track->Write(*o.contacts);
  out_->BeginFrame(*o.encoder, slot, o.in_flight);
  for (const Output::Recipient& r : o.recipients) out_->PushFrame(view.datagrams, r.address, r.socket, o.spec.format->keyed, receive_ns);
  out_->EndFrame();
}

// --- Announcements and control ----------------------------------------------------------------------

void Engine::OnSkeleton(const SkeletonAnnouncement& a, const Datagram& from) {
  // Control events may change recipient lists, which waiting frames point into: send those first.
  out_->Flush();
  Stream* existing = streams_.Find(a.stream);
  if (existing != nullptr && !streams_.Claim(*existing, from.from, now_ns_)) return Drop(DropReason::kForeignSource);
  Stream* replaced = nullptr;  // a full table: the stream the new one takes the place of
  if (existing == nullptr && streams_.size() >= config_.max_streams) {
    replaced = Replaceable(subscriptions_.Awaits(a.stream) || from.authenticated || Trusted(from.from));
    if (replaced == nullptr) return Drop(DropReason::kStreamLimit);
  }
  if (a.stream.empty() || a.stream.size() > kMaxStreamName) return Drop(DropReason::kStreamName);
  if (existing != nullptr && existing->announced && a.fingerprint == existing->announcement_fingerprint) return;
  Result<Skeleton> skeleton = a.Read("stream '" + std::string(a.stream) + "' from " + from.from.ToString());
  if (!skeleton) return Drop(DropReason::kBadSkeleton);
  if (replaced != nullptr) Forget(*replaced);
  // A stream exists from its first valid announcement, and belongs to the sender that made it.
  Stream& stream = existing != nullptr ? *existing : StreamNamed(a.stream);
  if (existing == nullptr) {
    streams_.Claim(stream, from.from, now_ns_);
    stream.proven = from.authenticated || Trusted(from.from);
  }
  stream.announced = true;
  stream.announcement_fingerprint = a.fingerprint;
  if (stream.skeleton && *stream.skeleton == *skeleton) return;
  SetSkeleton(stream, std::make_shared<const Skeleton>(std::move(*skeleton)));
}

bool Engine::Listened(const Stream& stream) {
  for (const Output* o : stream.outputs) {
    for (const Output::Recipient& r : o->recipients) {
      if (!r.subscription->is_static) return true;
    }
  }
  return false;
}

bool Engine::Trusted(const net::Endpoint& from) const { return !config_.takeover.empty() && net::Allowed(config_.takeover, from); }

Stream* Engine::Replaceable(bool preferred) {
  // A stream somebody subscribes to, or the configuration names, is never replaced. Of the rest, an
  // ordinary newcomer may take the place of one silent for stream_timeout_ms, so a table filled with
  // invented streams frees up within that instead of stream_forget_ms; a preferred newcomer (a stream a
  // client waits for, a keyed sender's, or one from a host in allow takeover) also the place of a live
  // stream no client wants, unless that stream was itself made by a keyed sender or a takeover host.
  // The longest silent goes first.
  const uint64_t timeout = uint64_t{config_.stream_timeout_ms} * 1'000'000;
  Stream* chosen = nullptr;
  streams_.ForEach([&](Stream& s) {
    if (streams_.Configured(s.name) || Listened(s)) return;
    const bool silent = now_ns_ - s.last_heard_ns > timeout;
    if (!silent && !(preferred && !s.proven && !Trusted(s.source))) return;
    if (chosen == nullptr || s.last_heard_ns < chosen->last_heard_ns) chosen = &s;
  });
  return chosen;
}

void Engine::Forget(Stream& stream) {
  std::erase(touched_, &stream);  // a pose of it waiting in this batch goes with it
  subscriptions_.RemoveAllOf(stream);
  streams_.Erase(stream);
}

void Engine::SetSkeleton(Stream& stream, std::shared_ptr<const Skeleton> skeleton) {
  streams_.SetSkeleton(stream, std::move(skeleton));
  for (Output* o : stream.outputs) outputs_.StartBuild(*o);
}

void Engine::OnControl(const ControlRequest& request, const Datagram& from) {
  out_->Flush();  // as in OnSkeleton
  const Admission::Verdict verdict = admission_.Check(request.token, from.from, now_ns_);
  if (verdict == Admission::Verdict::kChallenge) return Challenge(request, from, true);
  if (request.kind == ControlRequest::Kind::kStats) {
    AnswerStats(request, from);
  } else {
    subscriptions_.Serve(request, from, now_ns_, *out_, stats_.drops);
  }
  // Proven, with a token near its end: the next one comes with the answer.
  if (verdict == Admission::Verdict::kServeAndRenew) Challenge(request, from, false);
}

void Engine::Challenge(const ControlRequest& request, const Datagram& from, bool count_drop) {
  if (count_drop) Drop(DropReason::kUnproven);
  // An Unsubscribe needs no answer. A Heartbeat gets one, so that a client whose token the server no
  // longer takes (it restarted) learns it at once.
  if (request.kind == ControlRequest::Kind::kUnsubscribe || !admission_.AllowRequest(from.from, now_ns_)) return;
  request.replies->EncodeChallenge(request.request_id, admission_.Issue(from.from, now_ns_), challenge_);
  if (count_drop && !Admission::MayChallenge(challenge_.size(), from.bytes.size())) return;
  out_->Reply(challenge_, from.from, from.socket, request.replies->keyed());
}

void Engine::AnswerStats(const ControlRequest& request, const Datagram& from) {
  if (!admission_.AllowRequest(from.from, now_ns_)) return Drop(DropReason::kSubscriptionLimit);
  StatsInfo info = Snapshot(now_ns_, out_->counts());
  info.request_id = request.request_id;
  std::vector<uint8_t> bytes;
  EncodeStats(*request.replies, std::move(info), config_, bytes);
  out_->Reply(bytes, from.from, from.socket, request.replies->keyed());
}

StatsInfo Engine::Snapshot(uint64_t now_ns, const SendCounts& sends) const {
  return engine::Snapshot(now_ns - started_ns_, stats_, sends, streams_, outputs_, subscriptions_.size());
}

void Engine::CompleteBuild(std::unique_ptr<RetargetBuild> build, Outbox& out) {
  out_ = &out;
  if (Output* o = outputs_.Install(std::move(build))) {
    DescribeToGroups(*o, now_ns_, out);  // before its first frame
    subscriptions_.OnBuilt(*o, out, stats_.drops);
  }
  Finish();
}

// --- Housekeeping -----------------------------------------------------------------------------------

void Engine::Tick(uint64_t now_ns, Outbox& out) {
  now_ns_ = now_ns;
  out_ = &out;
  subscriptions_.Expire(now_ns);
  streams_.MarkStale(now_ns);
  // Streams nobody sends or listens to are forgotten, so invented names cannot pile up; destinations to
  // every stream go with them.
  const uint64_t forget = uint64_t{config_.stream_forget_ms} * 1'000'000;
  std::vector<Stream*> forgotten;
  streams_.ForEach([&](Stream& s) {
    if (now_ns - s.last_heard_ns > forget && !streams_.Configured(s.name) && !Listened(s)) forgotten.push_back(&s);
  });
  for (Stream* s : forgotten) Forget(*s);
  admission_.Expire(now_ns);
  outputs_.ForEach([&](Output& o) { DescribeToGroups(o, now_ns, out); });
  if (board_ != nullptr && streams_.version() + outputs_.version() != published_version_) PublishScene();
  Finish();
}

void Engine::PublishScene() {
  published_version_ = streams_.version() + outputs_.version();
  // Observers name a character as the configuration does; a file's own name is often its root node's.
  const auto character_name = [&](const std::shared_ptr<const Skeleton>& skeleton) {
    for (const auto& [name, known] : config_.characters) {
      if (known == skeleton) return name;
    }
    return skeleton->name();
  };
  ObservedScene scene;
  streams_.ForEach([&](const Stream& s) {
    if (s.skeleton && s.track) scene.streams.push_back({s.name, character_name(s.skeleton), s.skeleton, s.track});
  });
  std::sort(scene.streams.begin(), scene.streams.end(), [](const ObservedStream& a, const ObservedStream& b) { return a.name < b.name; });
  outputs_.ForEach([&](const Output& o) {
    if (o.state != Output::State::kReady || !o.track) return;
    ObservedOutput seen;
    seen.id = o.id;
    seen.stream = o.stream->name;
    seen.character = character_name(o.spec.target);
    seen.target = o.spec.target;
    seen.target_axes = o.spec.retarget.target_axes.value_or(o.spec.target->axes());
    seen.format = o.spec.format;
    seen.delivery = o.spec.delivery;
    seen.coverage = o.retarget->coverage;
    seen.root_joint = o.retarget->table.root.target_joint;
    for (const Output::Recipient& r : o.recipients) ++(r.subscription->is_static ? seen.destinations : seen.subscriptions);
    seen.track = o.track;
    seen.contacts = o.contact_track;
    scene.outputs.push_back(std::move(seen));
  });
  std::sort(scene.outputs.begin(), scene.outputs.end(), [](const ObservedOutput& a, const ObservedOutput& b) { return a.id < b.id; });
  board_->Publish(std::move(scene));
}

// --- Configuration ----------------------------------------------------------------------------------

void Engine::AddDestinations(const std::vector<bool>& running) {
  for (size_t i = 0; i < config_.destinations.size(); ++i) {
    if (i < running.size() && running[i]) continue;
    const Destination& d = config_.destinations[i];
    if (d.stream != kEveryStream) {
      AddDestination(config_, i, StreamNamed(d.stream), subscriptions_, now_ns_);
      continue;
    }
    std::vector<Stream*> streams;
    streams_.ForEach([&](Stream& s) { streams.push_back(&s); });
    for (Stream* s : streams) AddDestination(config_, i, *s, subscriptions_, now_ns_);
  }
}

void Engine::Reconfigure(EngineConfig config, uint64_t now_ns, Outbox& out) {
  now_ns_ = now_ns;
  out_ = &out;
  const std::vector<bool> running = CarryOver(config_, config, subscriptions_);
  admission_.Reconfigure(config);
  const EngineConfig previous = std::exchange(config_, std::move(config));
  out.Reserve(OutboxCapacity(config_));
  for (const auto& [stream, character] : config_.stream_skeletons) {
    Stream& s = StreamNamed(stream);
    const auto& skeleton = config_.characters.at(character);
    if (!s.announced && s.skeleton != skeleton) SetSkeleton(s, skeleton);
  }
  for (Output* o : OutputsToRebuild(previous, config_, outputs_)) outputs_.StartBuild(*o);
  AddDestinations(running);
  Finish();
}

}  // namespace animera::engine
