// SPDX-License-Identifier: MIT
#include "engine/engine.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include "kernel/retarget_job.h"
#include "rig/joint_map.h"

namespace animera::engine {

struct Engine::Stream {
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
  // The host it belongs to (source binding): set by the announcement that made it, or by the first
  // frame of a configured stream; `last_heard_ns` is when that host last sent a frame or announcement.
  net::Endpoint source;
  bool bound = false;
  uint64_t last_heard_ns = 0;
  // The newest pose of the current batch, published after the batch.
  SourcePose pending;
  bool has_pending = false;
  std::shared_ptr<PoseTrack> track;  // with a pose board: the newest pose, for observers
  uint64_t next_observed_ns = 0;     // poses arriving before this are not written to the board
};

struct Engine::Output {
  enum class State { kWaitingForSkeleton, kBuilding, kReady, kFailed };
  uint64_t id = 0;
  net::Endpoint requested_by;  // the host whose Subscribe made it (port 0); none for destinations
  Stream* stream = nullptr;
  OutputSpec spec;
  State state = State::kWaitingForSkeleton;
  uint32_t generation = 0;
  std::shared_ptr<const Retarget> retarget;
  std::unique_ptr<EgressEncoder> encoder;
  // The encoder's slots as plain data, read once when it is installed (they never change), so the frame
  // path reaches the kernel's output and the datagrams without a call into the encoder.
  struct SlotView {
    std::span<Quat> rotations;
    std::span<const std::span<const uint8_t>> datagrams;
  };
  std::vector<SlotView> slots;
  std::string failure;  // kFailed: the build's error
  // Where each frame goes, with the address copied in so the frame path reads only this list. Datagrams
  // in outgoing() point at these addresses; the list changes only on control calls, never while any
  // wait (FinishSend has run by then).
  struct Recipient {
    Subscription* subscription;
    net::Endpoint address;
    uint8_t socket;
  };
  std::vector<Recipient> recipients;
  size_t next_slot = 0;
  size_t waiting = 0;  // slots holding datagrams in outgoing()
  std::shared_ptr<PoseTrack> track;  // with a pose board, once ready: the newest target pose
  uint64_t next_observed_ns = 0;     // a clock output's frames before this are not written to the board
  // A delivery other than plain latest: the stream's frames on a timeline (made with the encoder), and
  // the pose sampled from it in the source's joint order, which the kernel then retargets. Slerp and
  // lerp commute with the kernel's per-joint sandwich and its affine root, so this equals interpolating
  // the retargeted frames.
  std::unique_ptr<timing::Timeline> timeline;
  timing::DeliveryCursor cursor;
  std::vector<Quat> sampled;
  FrameStamps newest;             // of the newest frame on the timeline
  uint64_t tick_ns = 0;           // clock: the period
  uint64_t next_tick_ns = 0;      // clock: when the next frame is due; 0: at the next OnClock
};

struct Engine::Subscription {
  uint64_t id = 0;
  net::Endpoint address;
  uint8_t socket = 0;
  bool is_static = false;  // a configured destination: no acknowledgements, heartbeats or expiry
  size_t destination = 0;  // which one (an index into the configuration's destinations)
  std::string stream;
  uint64_t request_id = 0;
  const ControlEncoder* replies = nullptr;
  Output* output = nullptr;  // null: the stream is not on the server yet, and `wanted` waits for it
  OutputSpec wanted;
  uint64_t last_heard_ns = 0;
};

namespace {

// Longer error messages are cut: an error that quotes a whole joint map must still fit an ack.
constexpr size_t kMaxAckMessage = 4096;
// A host at max_builds_per_host is told to subscribe again after this long: builds take milliseconds.
constexpr uint32_t kBusyRetryMs = 100;
// What an address that has not proven itself may get back, as a multiple of what it sent.
constexpr size_t kMaxAmplification = 3;

std::unique_ptr<AddressTokens> MakeTokens(const EngineConfig& config) {
  return std::make_unique<AddressTokens>(uint64_t{config.token_period_ms} * 1'000'000);
}

// Frame slots per output: one when only the newest frame of a batch is published, a ring when every
// frame is (several may then wait in outgoing() at once).
size_t SlotsFor(const EngineConfig& config) { return config.publish_every_frame ? 16 : 1; }

}  // namespace

bool SameOutput(const OutputSpec& a, const OutputSpec& b) {
  return a.format == b.format && a.delivery == b.delivery && a.joint_map == b.joint_map && a.preset == b.preset &&
         a.align_rest_pose == b.align_rest_pose && a.root_scale == b.root_scale && a.target_axes == b.target_axes && a.target && b.target &&
         (a.target == b.target || *a.target == *b.target);
}

void RetargetBuild::Run() {
  const Skeleton& target = *spec.target;
  Result<JointMap> map = !spec.joint_map.empty() ? ParseJointMap(spec.joint_map, where + " joint map", *source, target)
                         : !spec.preset.empty()  ? PresetJointMap(spec.preset, *source, target)
                                                 : Result<JointMap>(AutoJointMap(*source, target));
  if (!map) {
    result = map.error();
    return;
  }
  RetargetOptions options;
  options.align_rest_pose = spec.align_rest_pose;
  if (spec.root_scale > 0) options.root_scale = spec.root_scale;
  if (spec.target_axes) options.target_axes = *spec.target_axes;
  result = BuildRetarget(*source, target, *map, options);
  if (!result) return;
  Result<std::unique_ptr<EgressEncoder>> made =
      MakeEncoder(spec.format, EncoderSetup{stream, &target, &result->table, generation, slots, time_origin_ns});
  if (!made) {
    result = MakeError(where + ": " + made.message());
    return;
  }
  encoder = std::move(*made);
}

Engine::Engine(EngineConfig config, BuildQueue queue, uint64_t now_ns, PoseBoard* board)
    : config_(std::move(config)), queue_(std::move(queue)), started_ns_(now_ns), tokens_(MakeTokens(config_)), board_(board) {
  // Sized once for the most the configuration allows, so the frame path never grows them; a batch that
  // needs more is sent in parts (SetFlush).
  touched_.reserve(64);
  outgoing_.reserve(8 * (size_t{config_.max_subscriptions} + 64));
  sending_.reserve(outgoing_.capacity());
  for (const auto& [stream, character] : config_.stream_skeletons) SetSkeleton(StreamNamed(stream), config_.characters.at(character));
  AddDestinations(now_ns, {});
}

Engine::~Engine() = default;

size_t Engine::subscriber_count() const { return subscriptions_.size(); }
size_t Engine::output_count() const { return outputs_.size(); }

Engine::Stream& Engine::StreamNamed(std::string_view name) {
  auto it = streams_.find(name);
  if (it != streams_.end()) return *it->second;
  auto stream = std::make_unique<Stream>();
  stream->name = std::string(name);
  stream->outputs.reserve(16);
  stream->last_heard_ns = now_ns_;
  Stream& s = *stream;
  streams_.emplace(s.name, std::move(stream));
  if (touched_.capacity() < streams_.size()) touched_.reserve(streams_.size() * 2);
  for (size_t i = 0; i < config_.destinations.size(); ++i) {
    if (config_.destinations[i].stream == kEveryStream) AddDestination(i, s, now_ns_);
  }
  // Subscriptions that came before the stream.
  std::vector<Subscription*> waiting;
  for (auto& [id, sub] : subscriptions_) {
    if (!sub->is_static && sub->output == nullptr && sub->stream == s.name) waiting.push_back(sub.get());
  }
  for (Subscription* sub : waiting) {
    std::string over = OverBudget(s, sub->wanted);
    if (over.empty()) over = BuildsBusy(sub->address);
    if (!over.empty()) {
      Drop(DropReason::kSubscriptionLimit);
      SendAck(*sub, AckStatus::kError, "subscription to stream '" + s.name + "': " + over);
      Remove(*sub);
      continue;
    }
    Attach(*sub, OutputFor(s, std::move(sub->wanted), sub->address));
  }
  return s;
}

// --- Frame path -------------------------------------------------------------------------------------

void Engine::OnDatagrams(std::span<Datagram> batch, IngressDecoder& decoder, uint64_t now_ns) {
  now_ns_ = now_ns;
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
    Publish(*s);
    s->has_pending = false;
  }
  touched_.clear();
  decoder.EndBatch(*this);
}

bool Engine::Claim(Stream& stream, const net::Endpoint& from) {
  const bool owner = stream.bound && stream.source.SameHost(from);
  if (!owner) {
    const bool silent = now_ns_ - stream.last_heard_ns > uint64_t{config_.stream_timeout_ms} * 1'000'000;
    const bool may_take_over = !config_.takeover.empty() && net::Allowed(config_.takeover, from);
    if (stream.bound && !silent && !may_take_over) return false;
    stream.bound = true;
  }
  stream.source = from;  // the port may change: a restarted source, a new socket
  stream.last_heard_ns = now_ns_;
  return true;
}

void Engine::OnPose(SourcePose& pose, const Datagram& from) {
  auto it = streams_.find(pose.stream);
  if (it == streams_.end() || it->second->skeleton == nullptr) return Drop(DropReason::kUnknownStream);
  Stream& stream = *it->second;
  if (!Claim(stream, from.from)) return Drop(DropReason::kForeignSource);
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
  if (pose.send_time_ns != 0 && pose.send_time_ns <= pose.receive_ns) stats_.network_in.Record(pose.receive_ns - pose.send_time_ns);
  if (pose.capture_time_ns != 0 && pose.capture_time_ns <= pose.send_time_ns) {
    stats_.capture.Record(pose.send_time_ns - pose.capture_time_ns);
  }
  stream.pending = pose;
  if (config_.publish_every_frame) {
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
  const FrameStamps stamps{pose.sequence, pose.session, pose.capture_time_ns, pose.send_time_ns, pose.receive_ns};
  const bool observed = stream.track && pose.receive_ns >= stream.next_observed_ns;
  if (observed) {
    stream.track->Write(pose.rotations, pose.root_position);
    stream.next_observed_ns = pose.receive_ns + board_->interval_ns();
  }
  for (Output* o : stream.outputs) {
    if (o->state != Output::State::kReady || o->recipients.empty()) continue;
    if (o->timeline == nullptr) {
      Emit(*o, pose.rotations, pose.root_position, stamps, pose.receive_ns, observed);
      continue;
    }
    const timing::TimedFrame frame{pose.session, pose.sequence, static_cast<int64_t>(pose.capture_time_ns),
                                   static_cast<int64_t>(pose.receive_ns), pose.rotations, pose.root_position};
    if (!o->timeline->Add(frame)) continue;  // not newer on the source's clock
    o->newest = stamps;
    if (o->spec.delivery.mode == timing::DeliveryMode::kClock) continue;  // sent by OnClock
    timing::SampledPose sampled{o->sampled};
    if (!o->timeline->Sample(o->spec.delivery, static_cast<int64_t>(pose.receive_ns), o->cursor, sampled)) continue;
    FrameStamps at = stamps;
    at.pose_time_ns = static_cast<uint64_t>(sampled.source_time_ns);
    at.pose_server_time_ns = static_cast<uint64_t>(sampled.local_time_ns);
    Emit(*o, o->sampled, sampled.root, at, pose.receive_ns, observed);
  }
}

void Engine::OnClock(uint64_t now_ns) {
  for (Output* o : clocked_) {
    if (o->state != Output::State::kReady || o->recipients.empty() || o->stream->stale || now_ns < o->next_tick_ns) continue;
    o->next_tick_ns = o->next_tick_ns == 0 ? now_ns + o->tick_ns : o->next_tick_ns + o->tick_ns;
    if (o->next_tick_ns <= now_ns) o->next_tick_ns += (now_ns - o->next_tick_ns) / o->tick_ns * o->tick_ns + o->tick_ns;
    timing::SampledPose sampled{o->sampled};
    if (!o->timeline->Sample(o->spec.delivery, static_cast<int64_t>(now_ns), o->cursor, sampled)) continue;
    FrameStamps at = o->newest;
    at.pose_time_ns = static_cast<uint64_t>(sampled.source_time_ns);
    at.pose_server_time_ns = static_cast<uint64_t>(sampled.local_time_ns);
    // The board gets a clock's frames at its own interval, as Publish writes the streams'.
    const bool observed = o->track && now_ns >= o->next_observed_ns;
    if (observed) o->next_observed_ns = now_ns + board_->interval_ns();
    // The server stage counts from the tick: how long the frame took to go, not how long it was meant to wait.
    Emit(*o, o->sampled, sampled.root, at, now_ns, observed);
  }
}

uint64_t Engine::NextClockDeadline() const {
  uint64_t next = 0;
  for (const Output* o : clocked_) {
    if (o->state != Output::State::kReady || o->recipients.empty() || o->stream->stale) continue;
    const uint64_t due = o->next_tick_ns == 0 ? 1 : o->next_tick_ns;
    next = next == 0 ? due : std::min(next, due);
  }
  return next;
}

void Engine::Emit(Output& o, std::span<const Quat> source, Vec3 source_root, const FrameStamps& stamps, uint64_t receive_ns,
                  bool observed) {
  // Every slot of this output waits to be sent (only with publish_every_frame): send what waits first.
  if (o.waiting == o.slots.size()) Flush(nullptr, 0);
  if (o.waiting == o.slots.size()) {
    stats_.drops[static_cast<size_t>(DropReason::kSendFailed)] += o.recipients.size();
    return;
  }
  const size_t slot = o.next_slot;
  o.next_slot = slot + 1 == o.slots.size() ? 0 : slot + 1;
  ++o.waiting;
  const RetargetTable& table = o.retarget->table;
  Vec3 root(0.0f);
  const Output::SlotView& view = o.slots[slot];
  RetargetJob{&table, source, source_root, view.rotations, table.root.target_joint >= 0 ? &root : nullptr}.Run();
  // Finite by construction: unit rotations in (checked in OnPose) through unit sandwiches stay unit,
  // and the root out is at most kMaxRootScale * (kMaxJoints + 1) * kMaxCoordinate times a unit ratio
  // (offsets and root positions are bounded by kMaxCoordinate), about 1e15, far inside float. A
  // timeline's samples are unit rotations, and roots between or a bounded step past checked ones.
  o.encoder->Encode(slot, stamps, root);
  if (observed && o.track) o.track->Write(view.rotations, root);
  ++stats_.kernel_runs;
  sending_.push_back({&o, slot});
  for (const Output::Recipient& r : o.recipients) PushFrame(o, slot, view.datagrams, r.address, r.socket, receive_ns);
}

void Engine::PushFrame(Output& output, size_t slot, std::span<const std::span<const uint8_t>> datagrams,
                       const net::Endpoint& to, uint8_t socket, uint64_t receive_ns) {
  if (!flush_ && outgoing_.size() + datagrams.size() > outgoing_.capacity()) {
    Drop(DropReason::kSendFailed);  // no shell to send in parts (a test): this frame cannot go whole
    return;
  }
  for (size_t i = 0; i < datagrams.size(); ++i) {
    if (outgoing_.size() == outgoing_.capacity()) Flush(&output, slot);
    outgoing_.push_back({datagrams[i], &to, socket, true, i + 1 == datagrams.size(), receive_ns,
                         output.spec.format == OutputFormat::kNative});
  }
}

void Engine::Flush(Output* current, size_t slot) {
  if (!flush_ || outgoing_.empty()) return;
  flush_();
  // The output being pushed still has its slot in use (and its remaining datagrams to stamp).
  if (current != nullptr) {
    current->waiting = 1;
    sending_.push_back({current, slot});
  }
}

void Engine::StampSendTime(uint64_t now_ns) {
  send_ns_ = now_ns;
  for (const Slot& s : sending_) s.output->encoder->StampSendTime(s.slot, now_ns);
}

void Engine::FinishSend(std::span<const char> sent) {
  for (size_t i = 0; i < outgoing_.size() && i < sent.size(); ++i) {
    const Outbound& o = outgoing_[i];
    if (!o.is_frame) continue;
    frame_ok_ = frame_ok_ && sent[i];
    if (!o.ends_frame) continue;
    if (frame_ok_) {
      ++stats_.frames_out;
      if (send_ns_ >= o.receive_ns) stats_.server.Record(send_ns_ - o.receive_ns);
    } else {
      Drop(DropReason::kSendFailed);
    }
    frame_ok_ = true;
  }
  for (const Slot& s : sending_) s.output->waiting = 0;
  sending_.clear();
  outgoing_.clear();
  replies_.clear();
}

// --- Skeletons --------------------------------------------------------------------------------------

void Engine::OnSkeleton(const SkeletonAnnouncement& a, const Datagram& from) {
  auto it = streams_.find(a.stream);
  Stream* existing = it != streams_.end() ? it->second.get() : nullptr;
  if (existing != nullptr && !Claim(*existing, from.from)) return Drop(DropReason::kForeignSource);
  if (existing == nullptr && streams_.size() >= config_.max_streams) return Drop(DropReason::kStreamLimit);
  if (a.stream.empty() || a.stream.size() > kMaxStreamName) return Drop(DropReason::kStreamName);
  if (existing != nullptr && existing->announced && a.fingerprint == existing->announcement_fingerprint) return;
  Result<Skeleton> skeleton = a.Read("stream '" + std::string(a.stream) + "' from " + from.from.ToString());
  if (!skeleton) return Drop(DropReason::kBadSkeleton);
  // A stream exists from its first valid announcement, and belongs to the host that made it.
  Stream& stream = existing != nullptr ? *existing : StreamNamed(a.stream);
  if (existing == nullptr) Claim(stream, from.from);
  stream.announced = true;
  stream.announcement_fingerprint = a.fingerprint;
  if (stream.skeleton && *stream.skeleton == *skeleton) return;
  SetSkeleton(stream, std::make_shared<const Skeleton>(std::move(*skeleton)));
}

void Engine::SetSkeleton(Stream& stream, std::shared_ptr<const Skeleton> skeleton) {
  stream.skeleton = std::move(skeleton);
  // A new skeleton is a new sequence of frames, and every output of the stream must be rebuilt.
  stream.earlier_gaps += stream.sequence.gaps();
  stream.earlier_restarts += stream.sequence.restarts();
  stream.sequence.Reset();
  if (board_ != nullptr) {
    stream.track = std::make_shared<PoseTrack>(stream.skeleton->size());
    scene_changed_ = true;
  }
  for (Output* o : stream.outputs) StartBuild(*o);
}

// --- Outputs and subscriptions ----------------------------------------------------------------------

Engine::Output& Engine::OutputFor(Stream& stream, OutputSpec spec, const net::Endpoint& requester) {
  for (Output* o : stream.outputs) {
    if (SameOutput(o->spec, spec)) return *o;
  }
  auto output = std::make_unique<Output>();
  output->id = next_id_++;
  output->requested_by = requester.valid() ? requester.WithPort(0) : net::Endpoint();
  output->stream = &stream;
  output->spec = std::move(spec);
  output->recipients.reserve(4);
  Output& o = *output;
  stream.outputs.push_back(&o);
  outputs_.emplace(o.id, std::move(output));
  StartBuild(o);
  return o;
}

void Engine::Attach(Subscription& s, Output& output) {
  scene_changed_ = true;
  s.output = &output;
  output.recipients.push_back({&s, s.address, s.socket});
}

void Engine::Detach(Subscription& s) {
  Output* o = s.output;
  if (o == nullptr) return;
  scene_changed_ = true;
  s.output = nullptr;
  auto& list = o->recipients;
  list.erase(std::remove_if(list.begin(), list.end(), [&](const Output::Recipient& r) { return r.subscription == &s; }), list.end());
  if (!list.empty()) return;
  // Nobody receives it any more. Datagrams only wait in outgoing() between a call and FinishSend, never
  // when this runs, so no pending datagram points into its encoder; a build still running for it finds
  // no output when it completes.
  auto& outputs = o->stream->outputs;
  outputs.erase(std::remove(outputs.begin(), outputs.end(), o), outputs.end());
  clocked_.erase(std::remove(clocked_.begin(), clocked_.end(), o), clocked_.end());
  outputs_.erase(o->id);
}

void Engine::StartBuild(Output& o) {
  Stream& stream = *o.stream;
  if (stream.skeleton == nullptr) {
    o.state = Output::State::kWaitingForSkeleton;
    return;
  }
  o.state = Output::State::kBuilding;
  // Generations count builds across all outputs, so a subscription moved to another output never sees
  // its generation go back.
  o.generation = next_generation_++;
  auto build = std::make_unique<RetargetBuild>();
  build->output_id = o.id;
  build->generation = o.generation;
  build->source = stream.skeleton;
  build->spec = o.spec;
  build->stream = stream.name;
  build->where = "output " + std::string(OutputFormatName(o.spec.format)) + " of stream '" + stream.name + "' to '" +
                 o.spec.target->name() + "'";
  build->slots = SlotsFor(config_);
  build->time_origin_ns = started_ns_;
  queue_(std::move(build));
}

void Engine::CompleteBuild(std::unique_ptr<RetargetBuild> build) {
  auto it = outputs_.find(build->output_id);
  if (it == outputs_.end()) return;  // nobody wants it any more
  Output& o = *it->second;
  if (build->generation != o.generation) return;  // superseded by a newer build
  if (!build->result) {
    o.state = Output::State::kFailed;
    o.failure = build->result.message();
    o.retarget.reset();
    o.encoder.reset();
    o.slots.clear();
    // Subscribers are told and forgotten (the last one takes the output with it); destinations wait for
    // a skeleton that works.
    const std::string failure = o.failure;
    std::vector<Subscription*> recipients;
    for (const Output::Recipient& r : o.recipients) recipients.push_back(r.subscription);
    for (Subscription* s : recipients) {
      if (s->is_static) continue;
      SendAck(*s, AckStatus::kError, failure);
      Drop(DropReason::kBadSubscription);
      Remove(*s);
    }
    return;
  }
  o.retarget = std::make_shared<const Retarget>(std::move(*build->result));
  o.encoder = std::move(build->encoder);
  o.slots.clear();
  for (size_t i = 0; i < o.encoder->slots(); ++i) {
    o.slots.push_back({o.encoder->Rotations(i).first(o.retarget->table.target_joint_count), o.encoder->Datagrams(i)});
  }
  o.next_slot = 0;
  o.waiting = 0;
  const timing::Delivery& delivery = o.spec.delivery;
  if (delivery != timing::Delivery{}) {
    timing::TimelineOptions options;
    options.smooth = delivery.smooth;
    options.smoothing = delivery.smoothing;
    o.timeline = std::make_unique<timing::Timeline>(build->source->size(), options);
    o.sampled.assign(build->source->size(), Quat{});
    o.cursor = {};
    if (delivery.mode == timing::DeliveryMode::kClock) {
      o.tick_ns = static_cast<uint64_t>(std::llround(1e9 / delivery.rate_hz));
      o.next_tick_ns = 0;
      if (std::find(clocked_.begin(), clocked_.end(), &o) == clocked_.end()) clocked_.push_back(&o);
    }
  }
  o.state = Output::State::kReady;
  if (board_ != nullptr) o.track = std::make_shared<PoseTrack>(o.retarget->table.target_joint_count);
  scene_changed_ = true;
  std::vector<Subscription*> unanswerable;
  for (const Output::Recipient& r : o.recipients) {
    if (!Acknowledge(*r.subscription)) unanswerable.push_back(r.subscription);
  }
  for (Subscription* s : unanswerable) {
    Drop(DropReason::kBadSubscription);
    Remove(*s);
  }
}

bool Engine::Acknowledge(const Subscription& s) {
  if (s.output == nullptr) {
    return SendAck(s, AckStatus::kPending,
                   "stream '" + s.stream + "' is not on this server yet; the retarget is built when its source announces it");
  }
  const Output& o = *s.output;
  switch (o.state) {
    case Output::State::kReady: return SendAck(s, AckStatus::kOk, o.retarget->coverage.Summary());
    case Output::State::kWaitingForSkeleton:
      return SendAck(s, AckStatus::kPending,
                     "stream '" + o.stream->name + "' has not announced its skeleton yet; the retarget is built when it does");
    case Output::State::kBuilding: return true;  // acknowledged when the build completes
    case Output::State::kFailed: return SendAck(s, AckStatus::kError, o.failure);
  }
  return true;
}

bool Engine::SendAck(const Subscription& s, AckStatus status, const std::string& message) {
  if (s.is_static || s.replies == nullptr) return true;  // a destination asked for nothing
  AckInfo ack;
  ack.stream = s.stream;
  ack.request_id = s.request_id;
  ack.status = status;
  ack.message = message.substr(0, kMaxAckMessage);
  const Output* o = s.output;
  if (o != nullptr && o->retarget && status == AckStatus::kOk) {
    const Coverage& c = o->retarget->coverage;
    ack.mapped = static_cast<uint32_t>(c.mapped.size());
    ack.target_joint_count = static_cast<uint32_t>(c.target_joints);
    ack.source_joint_count = static_cast<uint32_t>(c.source_joints);
    ack.unmapped_targets = c.unmapped_targets;
    ack.unused_sources = c.unused_sources;
    ack.coverage_report = c.Format();
  }
  if (o != nullptr) {
    for (const Joint& j : o->spec.target->joints()) ack.target_joints.push_back(j.name);
  }
  ack.heartbeat_interval_ms = config_.heartbeat_interval_ms;
  ack.expiry_ms = config_.subscription_expiry_ms;
  std::vector<uint8_t> bytes;
  s.replies->EncodeAck(ack, bytes);
  const size_t max_reply = MaxReply();
  if (bytes.size() > max_reply) {
    // The report and the name lists are conveniences; the counts and the target's joint names are what
    // a client needs to read frames.
    ack.coverage_report.clear();
    ack.unmapped_targets.clear();
    ack.unused_sources.clear();
    s.replies->EncodeAck(ack, bytes);
  }
  const bool fits = bytes.size() <= max_reply;
  if (!fits) {
    AckInfo refusal;
    refusal.stream = s.stream;
    refusal.request_id = s.request_id;
    refusal.status = AckStatus::kError;
    refusal.message = "the answer to this subscription is " + std::to_string(bytes.size()) + " bytes, more than one datagram (" +
                      std::to_string(max_reply) + "): the target has too many joints or too long joint names";
    refusal.heartbeat_interval_ms = config_.heartbeat_interval_ms;
    refusal.expiry_ms = config_.subscription_expiry_ms;
    s.replies->EncodeAck(refusal, bytes);
  }
  Reply(s.address, s.socket, std::move(bytes));
  return fits;
}

void Engine::Reply(const net::Endpoint& to, uint8_t socket, std::vector<uint8_t> bytes) {
  auto reply = std::make_unique<PendingReply>(PendingReply{std::move(bytes), to});
  if (outgoing_.size() == outgoing_.capacity()) Flush(nullptr, 0);
  outgoing_.push_back({reply->bytes, &reply->to, socket, false, false, 0});
  replies_.push_back(std::move(reply));
}

bool Engine::AllowRequest(const net::Endpoint& from, uint64_t now_ns) {
  RequestBudget& b = budgets_[from.WithPort(0)];  // per host: a flood from many ports is one flood
  if (now_ns - b.window_start_ns >= 1'000'000'000ull) b.window_start_ns = now_ns, b.count = 0;
  return ++b.count <= config_.subscribe_requests_per_second;
}

void Engine::OnControl(const ControlRequest& request, const Datagram& from) {
  if (!config_.validate_addresses) return Serve(request, from);
  const AddressTokens::Verdict verdict = tokens_->Check(request.token, from.from, now_ns_);
  if (verdict == AddressTokens::Verdict::kInvalid) return Challenge(request, from, true);
  Serve(request, from);
  // Proven, with a token near its end: the next one comes with the answer.
  if (verdict == AddressTokens::Verdict::kRenew) Challenge(request, from, false);
}

void Engine::Challenge(const ControlRequest& request, const Datagram& from, bool count_drop) {
  if (count_drop) Drop(DropReason::kUnproven);
  // An Unsubscribe needs no answer. A Heartbeat gets one, so that a client whose token the server no
  // longer takes (it restarted) learns it at once.
  if (request.kind == ControlRequest::Kind::kUnsubscribe || !AllowRequest(from.from, now_ns_)) return;
  const AddressTokens::Token token = tokens_->Issue(from.from, now_ns_);
  std::vector<uint8_t> bytes;
  request.replies->EncodeChallenge(request.request_id, token, bytes);
  if (count_drop && bytes.size() > kMaxAmplification * from.bytes.size()) return;
  Reply(from.from, from.socket, std::move(bytes));
}

void Engine::Serve(const ControlRequest& request, const Datagram& from) {
  using Kind = ControlRequest::Kind;
  if (request.kind == Kind::kStats) return OnStatsRequest(request, from);
  if (request.kind == Kind::kSubscribe) return OnSubscribe(request, from);
  Subscription* existing = nullptr;
  if (auto found = by_key_.find(KeyView{from.from, request.stream}); found != by_key_.end()) {
    existing = subscriptions_.at(found->second).get();
  }
  if (existing == nullptr || existing->is_static) {
    Drop(DropReason::kUnknownSubscription);
    // A server that restarted no longer knows the client: say so, so the client subscribes again.
    if (request.kind == Kind::kHeartbeat && AllowRequest(from.from, now_ns_)) {
      AckInfo ack;
      ack.stream = std::string(request.stream);
      ack.request_id = request.request_id;
      ack.status = AckStatus::kError;
      ack.message = "not subscribed to stream '" + std::string(request.stream) + "'; subscribe again";
      std::vector<uint8_t> bytes;
      request.replies->EncodeAck(ack, bytes);
      Reply(from.from, from.socket, std::move(bytes));
    }
    return;
  }
  if (request.kind == Kind::kHeartbeat) {
    existing->last_heard_ns = now_ns_;
  } else {
    Remove(*existing);
  }
}

void Engine::OnSubscribe(const ControlRequest& request, const Datagram& from) {
  if (!AllowRequest(from.from, now_ns_)) {
    Drop(DropReason::kSubscriptionLimit);  // a flood: no answer, so it cannot be amplified
    return;
  }
  auto refuse = [&](DropReason reason, const std::string& why, uint32_t retry_after_ms = 0) {
    Drop(reason);
    AckInfo ack;
    ack.stream = std::string(request.stream);
    ack.request_id = request.request_id;
    ack.status = AckStatus::kError;
    ack.message = why.substr(0, kMaxAckMessage);
    ack.retry_after_ms = retry_after_ms;
    std::vector<uint8_t> bytes;
    request.replies->EncodeAck(ack, bytes);
    Reply(from.from, from.socket, std::move(bytes));
  };
  const std::string where = "subscription from " + from.from.ToString();
  if (request.stream.empty() || request.stream.size() > kMaxStreamName) {
    return refuse(DropReason::kStreamName, where + ": a stream name is 1 to " + std::to_string(kMaxStreamName) + " bytes");
  }
  // The limits that need nothing of the request's body come first: reading an inline skeleton of a
  // thousand joints costs far more than refusing it.
  Subscription* s = nullptr;
  if (auto found = by_key_.find(KeyView{from.from, request.stream}); found != by_key_.end()) {
    s = subscriptions_.at(found->second).get();
  }
  if (s == nullptr) {
    size_t from_address = 0;
    for (const auto& [id, other] : subscriptions_) from_address += other->address.SameHost(from.from);
    if (subscriptions_.size() >= config_.max_subscriptions || from_address >= config_.max_subscriptions_per_address) {
      return refuse(DropReason::kSubscriptionLimit, "subscription limit reached (" + std::to_string(config_.max_subscriptions) +
                                                        " in all, " + std::to_string(config_.max_subscriptions_per_address) +
                                                        " per address)");
    }
    if (const std::string busy = BuildsBusy(from.from); !busy.empty()) {
      return refuse(DropReason::kSubscriptionLimit, where + ": " + busy, kBusyRetryMs);
    }
  }
  Result<SubscriptionRequest> read = request.ReadSubscription(where);
  if (!read) return refuse(DropReason::kBadSubscription, read.message());
  SubscriptionRequest& r = *read;
  OutputSpec spec;
  if (r.target) {
    spec.target = std::make_shared<const Skeleton>(std::move(*r.target));
  } else if (!r.character.empty()) {
    auto character = config_.characters.find(r.character);
    if (character == config_.characters.end()) {
      std::string names;
      for (const auto& [name, skeleton] : config_.characters) names += (names.empty() ? "" : ", ") + name;
      return refuse(DropReason::kBadSubscription,
                    where + ": no character named '" + r.character + "' (this server has: " + names + ")");
    }
    spec.target = character->second;
  } else {
    return refuse(DropReason::kBadSubscription, where + ": names no target (give a character name or a skeleton)");
  }
  if (!r.joint_map.empty() && !r.preset.empty()) {
    return refuse(DropReason::kBadSubscription, where + ": give a joint map or a preset, not both");
  }
  spec.joint_map = std::move(r.joint_map);
  spec.preset = std::move(r.preset);
  spec.align_rest_pose = r.align_rest_pose;
  spec.root_scale = r.root_scale;
  spec.target_axes = r.target_axes;
  spec.delivery = r.delivery;

  if (s == nullptr) {
    auto fresh = std::make_unique<Subscription>();
    fresh->id = next_id_++;
    fresh->address = from.from;
    fresh->stream = std::string(request.stream);
    by_key_.emplace(SubscriptionKey{from.from, fresh->stream}, fresh->id);
    s = fresh.get();
    subscriptions_.emplace(s->id, std::move(fresh));
  }
  s->socket = from.socket;
  s->request_id = r.request_id;
  s->replies = request.replies;
  s->last_heard_ns = now_ns_;
  // A Subscribe creates no stream (anyone can send one): it waits for the stream's announcement.
  auto found_stream = streams_.find(request.stream);
  if (found_stream == streams_.end()) {
    Detach(*s);
    s->wanted = std::move(spec);
    Acknowledge(*s);
    return;
  }
  Stream& stream = *found_stream->second;
  // A repeated Subscribe (the client missed the answer) keeps its output and its build.
  if (s->output == nullptr || !SameOutput(s->output->spec, spec)) {
    if (const std::string over = OverBudget(stream, spec); !over.empty()) {
      Remove(*s);
      return refuse(DropReason::kSubscriptionLimit, where + ": " + over);
    }
    if (const std::string busy = BuildsBusy(from.from); !busy.empty()) {
      Remove(*s);
      return refuse(DropReason::kSubscriptionLimit, where + ": " + busy, kBusyRetryMs);
    }
    Detach(*s);
    Attach(*s, OutputFor(stream, std::move(spec), from.from));
  } else {
    for (Output::Recipient& recipient : s->output->recipients) {
      if (recipient.subscription == s) recipient.socket = s->socket;  // it may have come in on another socket
    }
  }
  if (s->output->state == Output::State::kFailed) {
    const std::string failure = s->output->failure;
    Drop(DropReason::kBadSubscription);
    SendAck(*s, AckStatus::kError, failure);
    Remove(*s);
    return;
  }
  if (!Acknowledge(*s)) {
    Drop(DropReason::kBadSubscription);
    Remove(*s);
  }
}

std::string Engine::OverBudget(const Stream& stream, const OutputSpec& spec) const {
  for (const Output* o : stream.outputs) {
    if (SameOutput(o->spec, spec)) return {};  // shared: costs nothing more
  }
  size_t joints = spec.target->size();
  for (const auto& [id, o] : outputs_) joints += o->spec.target->size();
  if (joints <= config_.max_output_joints) return {};
  return "the server's outputs would have " + std::to_string(joints) + " target joints, over its limit of " +
         std::to_string(config_.max_output_joints) + " (max_output_joints)";
}

std::string Engine::BuildsBusy(const net::Endpoint& host) const {
  const net::Endpoint requester = host.WithPort(0);
  size_t building = 0;
  for (const auto& [id, o] : outputs_) building += o->state == Output::State::kBuilding && o->requested_by == requester;
  if (building < config_.max_builds_per_host) return {};
  return std::to_string(building) + " retargets are already building for this host (max_builds_per_host); subscribe again shortly";
}

bool Engine::Configured(const std::string& stream) const {
  if (config_.stream_skeletons.count(stream) != 0) return true;
  return std::any_of(config_.destinations.begin(), config_.destinations.end(), [&](const Destination& d) { return d.stream == stream; });
}

void Engine::Forget(Stream& stream) {
  // Only destinations to every stream are left on it: they go with it, and so do its outputs.
  std::vector<Subscription*> recipients;
  for (const Output* o : stream.outputs) {
    for (const Output::Recipient& r : o->recipients) recipients.push_back(r.subscription);
  }
  for (Subscription* s : recipients) Remove(*s);
  streams_.erase(streams_.find(stream.name));
  scene_changed_ = true;
}

void Engine::Remove(Subscription& s) {
  Detach(s);
  if (auto it = by_key_.find(KeyView{s.address, s.stream}); it != by_key_.end() && it->second == s.id) by_key_.erase(it);
  subscriptions_.erase(s.id);
}

void Engine::OnStatsRequest(const ControlRequest& request, const Datagram& from) {
  if (!AllowRequest(from.from, now_ns_)) {
    Drop(DropReason::kSubscriptionLimit);
    return;
  }
  StatsInfo info = Snapshot(now_ns_);
  info.request_id = request.request_id;
  std::vector<uint8_t> bytes;
  request.replies->EncodeStats(info, bytes);
  const size_t max_reply = MaxReply();
  if (bytes.size() > max_reply) {
    // Too many streams for one datagram: the most listened to and busiest are listed, and
    // streams_total says how many there are.
    std::sort(info.streams.begin(), info.streams.end(), [](const StreamInfo& a, const StreamInfo& b) {
      return std::tie(a.subscribers, a.frames) > std::tie(b.subscribers, b.frames);
    });
    while (bytes.size() > max_reply && !info.streams.empty()) {
      const size_t keep = info.streams.size() * (max_reply - 1024) / bytes.size();
      info.streams.resize(std::min(keep, info.streams.size() - 1));
      request.replies->EncodeStats(info, bytes);
    }
  }
  Reply(from.from, from.socket, std::move(bytes));
}

StatsInfo Engine::Snapshot(uint64_t now_ns) const {
  StatsInfo info;
  info.uptime_ns = now_ns - started_ns_;
  info.datagrams_in = stats_.datagrams_in;
  info.frames_in = stats_.frames_in;
  info.frames_out = stats_.frames_out;
  info.subscribers = static_cast<uint32_t>(subscriptions_.size());
  info.outputs = static_cast<uint32_t>(outputs_.size());
  info.streams_total = static_cast<uint32_t>(streams_.size());
  for (size_t r = 1; r < stats_.drops.size(); ++r) {
    if (stats_.drops[r]) info.drops.emplace_back(std::string(DropReasonName(static_cast<DropReason>(r))), stats_.drops[r]);
  }
  auto stage = [&](const char* name, const LatencyHistogram& h) {
    info.latency.push_back({name, h.count(), h.Percentile(0.5), h.Percentile(0.9), h.Percentile(0.99), h.max()});
  };
  stage("server", stats_.server);
  stage("network_in", stats_.network_in);
  stage("source", stats_.capture);
  for (const auto& [name, s] : streams_) {
    uint32_t recipients = 0;
    for (const Output* o : s->outputs) recipients += static_cast<uint32_t>(o->recipients.size());
    info.streams.push_back({name, s->frames, s->earlier_gaps + s->sequence.gaps(), s->earlier_restarts + s->sequence.restarts(),
                            s->stale, recipients});
  }
  return info;
}

// --- Housekeeping -----------------------------------------------------------------------------------

void Engine::Tick(uint64_t now_ns) {
  now_ns_ = now_ns;
  const uint64_t expiry = uint64_t{config_.subscription_expiry_ms} * 1'000'000;
  std::vector<Subscription*> expired;
  for (auto& [id, s] : subscriptions_) {
    if (!s->is_static && now_ns - s->last_heard_ns > expiry) expired.push_back(s.get());
  }
  for (Subscription* s : expired) Remove(*s);
  const uint64_t timeout = uint64_t{config_.stream_timeout_ms} * 1'000'000;
  for (auto& [name, s] : streams_) {
    if (!s->stale && now_ns - s->last_frame_ns > timeout) s->stale = true;
  }
  // Streams nobody sends or listens to are forgotten, so invented names cannot pile up.
  const uint64_t forget = uint64_t{config_.stream_forget_ms} * 1'000'000;
  std::vector<std::string> forgotten;
  for (auto& [name, s] : streams_) {
    if (now_ns - s->last_heard_ns <= forget || Configured(name)) continue;
    bool listened = false;
    for (const Output* o : s->outputs) {
      for (const Output::Recipient& r : o->recipients) listened = listened || !r.subscription->is_static;
    }
    if (!listened) forgotten.push_back(name);
  }
  for (const std::string& name : forgotten) Forget(*streams_.at(name));
  for (auto it = budgets_.begin(); it != budgets_.end();) {
    it = now_ns - it->second.window_start_ns > 10'000'000'000ull ? budgets_.erase(it) : std::next(it);
  }
  if (board_ != nullptr && scene_changed_) PublishScene();
}

void Engine::PublishScene() {
  scene_changed_ = false;
  ObservedScene scene;
  for (const auto& [name, s] : streams_) {
    if (s->skeleton && s->track) scene.streams.push_back({s->name, s->skeleton, s->track});
  }
  std::sort(scene.streams.begin(), scene.streams.end(), [](const ObservedStream& a, const ObservedStream& b) { return a.name < b.name; });
  for (const auto& [id, o] : outputs_) {
    if (o->state != Output::State::kReady || !o->track) continue;
    ObservedOutput out;
    out.id = o->id;
    out.stream = o->stream->name;
    out.target = o->spec.target;
    out.target_axes = o->spec.target_axes.value_or(o->spec.target->axes());
    out.format = o->spec.format;
    out.coverage = o->retarget->coverage;
    out.root_joint = o->retarget->table.root.target_joint;
    for (const Output::Recipient& r : o->recipients) ++(r.subscription->is_static ? out.destinations : out.subscriptions);
    out.track = o->track;
    scene.outputs.push_back(std::move(out));
  }
  std::sort(scene.outputs.begin(), scene.outputs.end(), [](const ObservedOutput& a, const ObservedOutput& b) { return a.id < b.id; });
  board_->Publish(std::move(scene));
}

void Engine::AddDestination(size_t index, Stream& stream, uint64_t now_ns) {
  const Destination& d = config_.destinations[index];
  for (const Output* o : stream.outputs) {
    for (const Output::Recipient& r : o->recipients) {
      if (r.subscription->is_static && r.subscription->destination == index) return;  // already there
    }
  }
  auto s = std::make_unique<Subscription>();
  s->id = next_id_++;
  s->address = d.address;
  s->socket = kDestinationSocket;
  s->is_static = true;
  s->destination = index;
  s->stream = stream.name;
  s->last_heard_ns = now_ns;
  OutputSpec spec;
  spec.target = config_.characters.at(d.character);
  spec.preset = d.preset;
  spec.joint_map = d.joint_map;
  spec.align_rest_pose = d.align_rest_pose;
  spec.format = d.format;
  spec.delivery = d.delivery;
  Subscription& ref = *s;
  subscriptions_.emplace(s->id, std::move(s));
  Attach(ref, OutputFor(stream, std::move(spec)));
}

void Engine::AddDestinations(uint64_t now_ns, const std::vector<bool>& running) {
  now_ns_ = now_ns;
  for (size_t i = 0; i < config_.destinations.size(); ++i) {
    if (i < running.size() && running[i]) continue;
    const Destination& d = config_.destinations[i];
    if (d.stream == kEveryStream) {
      std::vector<Stream*> streams;
      for (auto& [name, s] : streams_) streams.push_back(s.get());
      for (Stream* s : streams) AddDestination(i, *s, now_ns);
    } else {
      AddDestination(i, StreamNamed(d.stream), now_ns);
    }
  }
}

void Engine::Reconfigure(EngineConfig config, uint64_t now_ns) {
  now_ns_ = now_ns;
  // What did not change keeps running: a character equal to the running one keeps the running
  // definition (so its outputs are not rebuilt), a destination equal to a running one its subscription.
  for (auto& [name, skeleton] : config.characters) {
    auto running = config_.characters.find(name);
    if (running != config_.characters.end() && *running->second == *skeleton) skeleton = running->second;
  }
  std::vector<int> kept_as(config_.destinations.size(), -1);  // running destination -> its index in `config`
  std::vector<bool> running(config.destinations.size(), false);
  for (size_t i = 0; i < config_.destinations.size(); ++i) {
    const Destination& was = config_.destinations[i];
    for (size_t j = 0; j < config.destinations.size(); ++j) {
      const Destination& is = config.destinations[j];
      if (!running[j] && was == is && config_.characters.at(was.character) == config.characters.at(is.character)) {
        kept_as[i] = static_cast<int>(j);
        running[j] = true;
        break;
      }
    }
  }
  std::vector<Subscription*> removed;
  for (auto& [id, s] : subscriptions_) {
    if (!s->is_static) continue;
    if (kept_as[s->destination] < 0) {
      removed.push_back(s.get());
    } else {
      s->destination = static_cast<size_t>(kept_as[s->destination]);
    }
  }
  for (Subscription* s : removed) Remove(*s);
  const bool slots_changed = SlotsFor(config) != SlotsFor(config_);
  // A new period is a new key: tokens issued under the old one are challenged again.
  if (config.token_period_ms != config_.token_period_ms) tokens_ = MakeTokens(config);
  const EngineConfig previous = std::exchange(config_, std::move(config));
  outgoing_.reserve(8 * (size_t{config_.max_subscriptions} + 64));
  sending_.reserve(outgoing_.capacity());
  for (const auto& [stream, character] : config_.stream_skeletons) {
    Stream& s = StreamNamed(stream);
    const auto& skeleton = config_.characters.at(character);
    if (!s.announced && s.skeleton != skeleton) SetSkeleton(s, skeleton);
  }
  // Outputs to a changed character take its new definition; their subscribers move with them.
  std::vector<Output*> changed;
  for (auto& [id, o] : outputs_) {
    bool rebuild = slots_changed && o->state != Output::State::kWaitingForSkeleton;
    for (const auto& [name, skeleton] : previous.characters) {
      if (skeleton != o->spec.target) continue;
      auto now = config_.characters.find(name);
      if (now != config_.characters.end() && now->second != skeleton) {
        o->spec.target = now->second;
        rebuild = true;
      }
    }
    if (rebuild) changed.push_back(o.get());
  }
  for (Output* o : changed) StartBuild(*o);
  AddDestinations(now_ns, running);
}

}  // namespace animera::engine
