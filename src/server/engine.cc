// SPDX-License-Identifier: MIT
#include "server/engine.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "kernel/retarget_job.h"
#include "rig/joint_map.h"

namespace animera::server {

using wire::DropReason;

struct Engine::Stream {
  std::string name;
  std::shared_ptr<const Skeleton> skeleton;  // null: frames are dropped until one is known
  bool announced = false;                    // from the source (else from the configuration)
  uint64_t announcement_hash = 0;            // of the last announcement's bytes, to skip repeats cheaply
  wire::SequenceTracker sequence;
  uint64_t earlier_gaps = 0, earlier_restarts = 0;  // from before the tracker was last reset
  uint64_t frames = 0;
  uint64_t last_frame_ns = 0;
  bool stale = true;
  std::vector<Subscriber*> subscribers;      // all, ready or not
  // The newest frame of the current batch, published after the batch.
  const fb::SourceFrame* pending = nullptr;
  uint64_t pending_receive_ns = 0;
};

struct Engine::Subscriber {
  enum class State { kWaitingForSkeleton, kBuilding, kReady };
  uint64_t id = 0;
  net::Endpoint address;
  uint8_t socket = 0;
  wire::SubscriptionRequest request;
  std::shared_ptr<const Skeleton> target;
  bool is_static = false;  // a configured destination: no heartbeats, no expiry
  State state = State::kWaitingForSkeleton;
  uint32_t generation = 0;
  std::shared_ptr<const Rig> rig;
  uint64_t last_heard_ns = 0;
  // Finished TargetFrames built once when the rig is ready and then rewritten in place each frame: the
  // layout never changes (same stream, same joint count, every field present), so a frame costs the
  // kernel writing rotations straight into the buffer and a handful of scalar stores. Used in turn, so
  // frames waiting in outgoing() keep their bytes: one when only the newest frame of a batch is
  // published, a ring when every frame is.
  std::vector<AlignedVector<uint8_t>> frames;
  size_t next_frame = 0;
  size_t frames_waiting = 0;  // in outgoing()
  Stream* stream = nullptr;
};

namespace {

uint64_t Fnv1a(std::span<const uint8_t> bytes) {
  uint64_t h = 1469598103934665603ull;
  for (uint8_t b : bytes) h = (h ^ b) * 1099511628211ull;
  return h;
}

bool SameSkeleton(const Skeleton& a, const Skeleton& b) {
  if (a.size() != b.size() || !(a.axes() == b.axes())) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    const Joint &x = a[i], &y = b[i];
    if (x.name != y.name || x.parent != y.parent || x.offset != y.offset || !(x.rest_rotation == y.rest_rotation)) return false;
  }
  return true;
}

}  // namespace

void RigBuild::Run() {
  Result<JointMap> map = !request.joint_map.empty() ? ParseJointMap(request.joint_map, where + " joint map", *source, *target)
                         : !request.preset.empty()  ? PresetJointMap(request.preset, *source, *target)
                                                    : Result<JointMap>(AutoJointMap(*source, *target));
  if (!map) {
    result = map.error();
    return;
  }
  RigOptions options;
  options.align_rest_pose = request.align_rest_pose;
  if (request.root_scale > 0) options.root_scale = request.root_scale;
  if (request.target_axes) options.target_axes = *request.target_axes;
  result = BuildRig(*source, *target, *map, options);
}

Engine::Engine(ServerConfig config, BuildQueue queue, uint64_t now_ns)
    : config_(std::move(config)), queue_(std::move(queue)), started_ns_(now_ns) {
  // Sized once for the most the configuration allows, so the frame path never grows them.
  touched_.reserve(64);
  outgoing_.reserve(config_.max_subscriptions + 64);
  outgoing_owner_.reserve(config_.max_subscriptions + 64);
  for (const auto& [stream, rig] : config_.stream_skeletons) SetSkeleton(StreamNamed(stream), config_.rigs.at(rig));
  AddDestinations(now_ns);
}

Engine::~Engine() = default;

size_t Engine::subscriber_count() const { return subscribers_.size(); }

Engine::Stream& Engine::StreamNamed(std::string_view name) {
  auto it = streams_.find(name);
  if (it != streams_.end()) return *it->second;
  auto stream = std::make_unique<Stream>();
  stream->name = std::string(name);
  stream->subscribers.reserve(16);
  Stream& s = *stream;
  streams_.emplace(s.name, std::move(stream));
  if (touched_.capacity() < streams_.size()) touched_.reserve(streams_.size() * 2);
  return s;
}

// --- Frame path -------------------------------------------------------------------------------------

wire::Inspection Engine::Admit(const Inbound& d) {
  ++stats_.datagrams_in;
  wire::Inspection inspection;
  inspection.drop = DropReason::kTooLarge;
  if (!d.truncated) inspection = wire::Inspect(d.bytes);
  if (inspection.drop != DropReason::kNone) Drop(inspection.drop);
  return inspection;
}

void Engine::OnIngress(std::span<Inbound> batch) {
  touched_.clear();
  for (Inbound& d : batch) {
    const wire::Inspection inspection = Admit(d);
    if (inspection.drop != DropReason::kNone) continue;
    switch (inspection.kind) {
      case wire::MessageKind::kSourceFrame: OnSourceFrame(d); break;
      case wire::MessageKind::kSkeletonAnnouncement: OnAnnouncement(d); break;
      default: Drop(DropReason::kWrongPort); break;
    }
  }
  for (Stream* s : touched_) {
    Publish(*s);
    s->pending = nullptr;
  }
  touched_.clear();
}

void Engine::OnSourceFrame(Inbound& d) {
  const fb::SourceFrame* frame = fb::GetSourceFrame(d.bytes.data());
  const std::string_view name(frame->stream()->data(), frame->stream()->size());
  auto it = streams_.find(name);
  if (it == streams_.end() || it->second->skeleton == nullptr) {
    Drop(DropReason::kUnknownStream);
    return;
  }
  Stream& stream = *it->second;
  if (frame->rotations()->size() != stream.skeleton->size()) {
    Drop(DropReason::kJointCountMismatch);
    return;
  }
  // The datagram is our receive buffer, so the verified rotations may be renormalised where they lie.
  const std::span<Quat> rotations(const_cast<Quat*>(wire::Rotations(*frame).data()), frame->rotations()->size());
  if (const DropReason r = wire::CheckRotations(rotations); r != DropReason::kNone) {
    Drop(r);
    return;
  }
  const Vec3 root = wire::ToVec3(frame->root_position());
  if (!std::isfinite(root.x) || !std::isfinite(root.y) || !std::isfinite(root.z)) {
    Drop(DropReason::kNonFinite);
    return;
  }
  const wire::SequenceVerdict verdict = stream.sequence.Observe(frame->session(), frame->sequence());
  if (verdict.kind == wire::SequenceVerdict::Kind::kDuplicate) {
    Drop(DropReason::kDuplicate);
    return;
  }
  if (verdict.kind == wire::SequenceVerdict::Kind::kStale) {
    Drop(DropReason::kStale);
    return;
  }
  ++stats_.frames_in;
  ++stream.frames;
  stream.last_frame_ns = d.receive_ns;
  stream.stale = false;
  if (frame->send_time_ns() != 0 && frame->send_time_ns() <= d.receive_ns) stats_.network_in.Record(d.receive_ns - frame->send_time_ns());
  if (frame->capture_time_ns() != 0 && frame->capture_time_ns() <= frame->send_time_ns()) {
    stats_.capture.Record(frame->send_time_ns() - frame->capture_time_ns());
  }
  if (config_.publish_every_frame) {
    stream.pending = frame;
    stream.pending_receive_ns = d.receive_ns;
    Publish(stream);
    stream.pending = nullptr;
    return;
  }
  if (stream.pending != nullptr) {
    Drop(DropReason::kSupersededInBatch);  // only the newest pose of a batch goes out
  } else {
    touched_.push_back(&stream);
  }
  stream.pending = frame;
  stream.pending_receive_ns = d.receive_ns;
}

void Engine::Publish(Stream& stream) {
  const fb::SourceFrame& frame = *stream.pending;
  const std::span<const Quat> source = wire::Rotations(frame);
  const Vec3 root_in = wire::ToVec3(frame.root_position());
  for (Subscriber* s : stream.subscribers) {
    if (s->state != Subscriber::State::kReady) continue;
    // Every prebuilt frame of this subscriber waits to be sent (only with publish_every_frame), or
    // outgoing() is full: the shell sends what is waiting first.
    if ((s->frames_waiting == s->frames.size() || outgoing_.size() == outgoing_.capacity()) && flush_) flush_();
    if (s->frames_waiting == s->frames.size() || outgoing_.size() == outgoing_.capacity()) continue;
    const RigTable& table = s->rig->table;
    AlignedVector<uint8_t>& bytes = s->frames[s->next_frame];
    s->next_frame = (s->next_frame + 1) % s->frames.size();
    ++s->frames_waiting;
    fb::TargetFrame* t = fb::GetMutableTargetFrame(bytes.data());
    Vec3 root_out(0.0f);
    RetargetJob{&table, source, root_in,
                std::span<Quat>(reinterpret_cast<Quat*>(t->mutable_rotations()->data()), table.target_joint_count),
                table.root.target_joint >= 0 ? &root_out : nullptr}
        .Run();
    t->mutate_sequence(frame.sequence());
    t->mutate_capture_time_ns(frame.capture_time_ns());
    t->mutate_source_send_time_ns(frame.send_time_ns());
    t->mutate_server_receive_time_ns(stream.pending_receive_ns);
    t->mutate_source_session(frame.session());
    fb::Vec3* root = t->mutable_root_position();
    root->mutate_x(root_out.x);
    root->mutate_y(root_out.y);
    root->mutate_z(root_out.z);
    outgoing_.push_back({std::span<const uint8_t>(bytes.data(), bytes.size()), &s->address, s->socket, true});
    outgoing_owner_.push_back(s);
  }
}

void Engine::StampSendTime(uint64_t now_ns) {
  for (const Outbound& o : outgoing_) {
    if (!o.is_frame) continue;
    auto* frame = flatbuffers::GetMutableRoot<fb::TargetFrame>(const_cast<uint8_t*>(o.bytes.data()));
    frame->mutate_server_send_time_ns(now_ns);
  }
}

void Engine::FinishSend(std::span<const char> sent) {
  for (size_t i = 0; i < outgoing_.size() && i < sent.size(); ++i) {
    const Outbound& o = outgoing_[i];
    if (!o.is_frame) continue;
    if (!sent[i]) {
      Drop(DropReason::kSendFailed);
      continue;
    }
    ++stats_.frames_out;
    const fb::TargetFrame* f = fb::GetTargetFrame(o.bytes.data());
    if (f->server_send_time_ns() >= f->server_receive_time_ns()) {
      stats_.server.Record(f->server_send_time_ns() - f->server_receive_time_ns());
    }
  }
  for (Subscriber* s : outgoing_owner_) s->frames_waiting = 0;
  outgoing_.clear();
  outgoing_owner_.clear();
  replies_.clear();
  reply_to_.clear();
}

// --- Skeletons --------------------------------------------------------------------------------------

void Engine::OnAnnouncement(const Inbound& d) {
  const fb::SkeletonAnnouncement* a = fb::GetSkeletonAnnouncement(d.bytes.data());
  Stream& stream = StreamNamed(std::string_view(a->stream()->data(), a->stream()->size()));
  // Sources repeat their announcement; identical bytes need no parsing (and no allocation).
  const uint64_t hash = Fnv1a(d.bytes);
  if (stream.announced && hash == stream.announcement_hash) return;
  Result<Skeleton> skeleton = wire::ReadSkeleton(*a->skeleton(), "stream '" + stream.name + "' from " + d.from.ToString());
  if (!skeleton) {
    Drop(DropReason::kBadSkeleton);
    return;
  }
  stream.announced = true;
  stream.announcement_hash = hash;
  if (stream.skeleton && SameSkeleton(*stream.skeleton, *skeleton)) return;
  SetSkeleton(stream, std::make_shared<const Skeleton>(std::move(*skeleton)));
}

void Engine::SetSkeleton(Stream& stream, std::shared_ptr<const Skeleton> skeleton) {
  stream.skeleton = std::move(skeleton);
  // A new skeleton is a new sequence of frames, and every rig on the stream must be rebuilt.
  stream.earlier_gaps += stream.sequence.gaps();
  stream.earlier_restarts += stream.sequence.restarts();
  stream.sequence.Reset();
  for (Subscriber* s : stream.subscribers) StartBuild(*s);
}

// --- Subscriptions ----------------------------------------------------------------------------------

void Engine::StartBuild(Subscriber& s) {
  Stream& stream = *s.stream;
  if (stream.skeleton == nullptr) {
    s.state = Subscriber::State::kWaitingForSkeleton;
    return;
  }
  s.state = Subscriber::State::kBuilding;
  ++s.generation;
  auto build = std::make_unique<RigBuild>();
  build->subscriber_id = s.id;
  build->generation = s.generation;
  build->source = stream.skeleton;
  build->target = s.target;
  build->request = s.request;
  build->where = "subscriber " + s.address.ToString() + " of stream '" + stream.name + "'";
  queue_(std::move(build));
}

void Engine::CompleteBuild(std::unique_ptr<RigBuild> build) {
  auto it = subscribers_.find(build->subscriber_id);
  if (it == subscribers_.end()) return;  // unsubscribed meanwhile
  Subscriber& s = *it->second;
  if (build->generation != s.generation) return;  // superseded by a newer build
  if (!build->result) {
    SendAck(s, fb::AckStatus::Error, build->result.message());
    if (!s.is_static) {
      Drop(DropReason::kBadSubscription);
      Remove(s);
    }
    return;
  }
  s.rig = std::make_shared<const Rig>(std::move(*build->result));
  s.state = Subscriber::State::kReady;
  BuildFrameTemplates(s);
  SendAck(s, fb::AckStatus::Ok, s.rig->coverage.Summary());
}

void Engine::BuildFrameTemplates(Subscriber& s) {
  // Every field is written (ForceDefaults) so each can be rewritten in place; the rotations are 64-byte
  // aligned in the buffer, and the buffer itself is, so the kernel's full-width stores never split a
  // cache line.
  flatbuffers::FlatBufferBuilder b(1024);
  b.ForceDefaults(true);
  const uint32_t joints = s.rig->table.target_joint_count;
  const auto name = b.CreateString(s.stream->name);
  b.ForceVectorAlignment(joints, sizeof(fb::Quat), 64);
  fb::Quat* rotations = nullptr;
  const auto vector = b.CreateUninitializedVectorOfStructs<fb::Quat>(joints, &rotations);
  for (uint32_t j = 0; j < joints; ++j) rotations[j] = fb::Quat(0, 0, 0, 1);
  fb::TargetFrameBuilder t(b);
  t.add_stream(name);
  t.add_sequence(0);
  t.add_capture_time_ns(0);
  t.add_source_send_time_ns(0);
  t.add_server_receive_time_ns(0);
  t.add_server_send_time_ns(0);
  t.add_rotations(vector);
  const fb::Vec3 root(0, 0, 0);
  t.add_root_position(&root);
  t.add_root_joint(s.rig->table.root.target_joint);
  t.add_rig_generation(s.generation);
  t.add_source_session(0);
  b.Finish(t.Finish(), fb::TargetFrameIdentifier());
  const size_t ring = config_.publish_every_frame ? 16 : 1;
  s.frames.assign(ring, AlignedVector<uint8_t>(b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()));
  s.next_frame = 0;
}

void Engine::SendAck(Subscriber& s, fb::AckStatus status, const std::string& message) {
  if (s.is_static) return;  // a destination asked for nothing
  wire::AckInfo ack;
  ack.stream = s.request.stream;
  ack.request_id = s.request.request_id;
  ack.status = status;
  ack.message = message;
  if (s.rig) {
    const Coverage& c = s.rig->coverage;
    ack.mapped = static_cast<uint32_t>(c.mapped.size());
    ack.target_joint_count = static_cast<uint32_t>(c.target_joints);
    ack.source_joint_count = static_cast<uint32_t>(c.source_joints);
    ack.unmapped_targets = c.unmapped_targets;
    ack.unused_sources = c.unused_sources;
    ack.coverage_report = c.Format();
  }
  if (s.target) {
    for (const Joint& j : s.target->joints()) ack.target_joints.push_back(j.name);
  }
  ack.heartbeat_interval_ms = config_.heartbeat_interval_ms;
  ack.expiry_ms = config_.subscription_expiry_ms;
  Inbound to;
  to.from = s.address;
  to.socket = s.socket;
  Reply(to, [&](flatbuffers::FlatBufferBuilder& b) { wire::BuildSubscriptionAck(b, ack); });
}

void Engine::Reply(const Inbound& to, std::function<void(flatbuffers::FlatBufferBuilder&)> build) {
  auto builder = std::make_unique<flatbuffers::FlatBufferBuilder>(512);
  build(*builder);
  auto address = std::make_unique<net::Endpoint>(to.from);
  outgoing_.push_back({wire::Bytes(*builder), address.get(), to.socket, false});
  replies_.push_back(std::move(builder));
  reply_to_.push_back(std::move(address));
}

bool Engine::AllowRequest(const net::Endpoint& from, uint64_t now_ns) {
  RequestBudget& b = budgets_[from];
  if (now_ns - b.window_start_ns >= 1'000'000'000ull) b.window_start_ns = now_ns, b.count = 0;
  return ++b.count <= config_.subscribe_requests_per_second;
}

void Engine::OnSubscriber(std::span<Inbound> batch, uint64_t now_ns) {
  for (Inbound& d : batch) {
    const wire::Inspection inspection = Admit(d);
    if (inspection.drop != DropReason::kNone) continue;
    switch (inspection.kind) {
      case wire::MessageKind::kSubscription: OnSubscription(d, now_ns); break;
      case wire::MessageKind::kStatsRequest: OnStatsRequest(d, now_ns); break;
      default: Drop(DropReason::kWrongPort); break;
    }
  }
}

void Engine::OnSubscription(const Inbound& d, uint64_t now_ns) {
  const fb::Subscription* message = fb::GetSubscription(d.bytes.data());
  const std::string_view stream_name(message->stream()->data(), message->stream()->size());
  Subscriber* existing = nullptr;
  if (auto found = by_key_.find(KeyView{d.from, stream_name}); found != by_key_.end()) {
    existing = subscribers_.at(found->second).get();
  }
  if (message->action() == fb::SubscriptionAction::Heartbeat || message->action() == fb::SubscriptionAction::Unsubscribe) {
    if (existing == nullptr || existing->is_static) {
      Drop(DropReason::kUnknownSubscription);
      // A server that restarted no longer knows the client: say so, so the client subscribes again.
      if (message->action() == fb::SubscriptionAction::Heartbeat && AllowRequest(d.from, now_ns)) {
        wire::AckInfo ack;
        ack.stream = std::string(stream_name);
        ack.request_id = message->request_id();
        ack.status = fb::AckStatus::Error;
        ack.message = "not subscribed to stream '" + std::string(stream_name) + "'; subscribe again";
        Reply(d, [&](flatbuffers::FlatBufferBuilder& b) { wire::BuildSubscriptionAck(b, ack); });
      }
      return;
    }
    if (message->action() == fb::SubscriptionAction::Heartbeat) {
      existing->last_heard_ns = now_ns;
    } else {
      Remove(*existing);
    }
    return;
  }

  if (!AllowRequest(d.from, now_ns)) {
    Drop(DropReason::kSubscriptionLimit);  // a flood: no answer, so it cannot be amplified
    return;
  }
  auto refuse = [&](DropReason reason, const std::string& why) {
    Drop(reason);
    wire::AckInfo ack;
    ack.stream = std::string(stream_name);
    ack.request_id = message->request_id();
    ack.status = fb::AckStatus::Error;
    ack.message = why;
    Reply(d, [&](flatbuffers::FlatBufferBuilder& b) { wire::BuildSubscriptionAck(b, ack); });
  };
  const std::string where = "subscription from " + d.from.ToString();
  Result<wire::SubscriptionRequest> request = wire::ReadSubscription(*message, where);
  if (!request) return refuse(DropReason::kBadSubscription, request.message());
  std::shared_ptr<const Skeleton> target;
  if (request->target) {
    target = std::make_shared<const Skeleton>(std::move(*request->target));
    request->target.reset();
  } else if (!request->rig_name.empty()) {
    auto rig = config_.rigs.find(request->rig_name);
    if (rig == config_.rigs.end()) {
      std::string names;
      for (const auto& [name, skeleton] : config_.rigs) names += (names.empty() ? "" : ", ") + name;
      return refuse(DropReason::kBadSubscription, where + ": no rig named '" + request->rig_name + "' (this server has: " + names + ")");
    }
    target = rig->second;
  } else {
    return refuse(DropReason::kBadSubscription, where + ": names no target (give a rig name or a skeleton)");
  }
  if (!request->joint_map.empty() && !request->preset.empty()) {
    return refuse(DropReason::kBadSubscription, where + ": give a joint map or a preset, not both");
  }

  Subscriber* s = existing;
  if (s == nullptr) {
    size_t from_address = 0;
    for (auto& [id, other] : subscribers_) from_address += other->address == d.from;
    if (subscribers_.size() >= config_.max_subscriptions || from_address >= config_.max_subscriptions_per_address) {
      return refuse(DropReason::kSubscriptionLimit, "subscription limit reached (" + std::to_string(config_.max_subscriptions) +
                                                        " in all, " + std::to_string(config_.max_subscriptions_per_address) +
                                                        " per address)");
    }
    auto fresh = std::make_unique<Subscriber>();
    fresh->id = next_subscriber_id_++;
    fresh->address = d.from;
    by_key_.emplace(SubscriberKey{d.from, std::string(stream_name)}, fresh->id);
    fresh->stream = &StreamNamed(stream_name);
    fresh->stream->subscribers.push_back(fresh.get());
    s = fresh.get();
    subscribers_.emplace(s->id, std::move(fresh));
  }
  s->socket = d.socket;
  s->request = std::move(*request);
  s->target = std::move(target);
  s->last_heard_ns = now_ns;
  StartBuild(*s);
  if (s->state == Subscriber::State::kWaitingForSkeleton) {
    SendAck(*s, fb::AckStatus::Pending, "stream '" + s->stream->name + "' has not announced its skeleton yet; the rig is built when it does");
  }
}

void Engine::Remove(Subscriber& s) {
  // Frames only wait in outgoing() between OnIngress and FinishSend, never when this runs, so no
  // pending datagram points into the builder that goes with the subscriber.
  auto& list = s.stream->subscribers;
  list.erase(std::remove(list.begin(), list.end(), &s), list.end());
  if (auto it = by_key_.find(KeyView{s.address, s.stream->name}); it != by_key_.end() && it->second == s.id) by_key_.erase(it);
  subscribers_.erase(s.id);
}

void Engine::OnStatsRequest(const Inbound& d, uint64_t now_ns) {
  if (!AllowRequest(d.from, now_ns)) {
    Drop(DropReason::kSubscriptionLimit);
    return;
  }
  wire::StatsInfo info = Snapshot(now_ns);
  info.request_id = fb::GetStatsRequest(d.bytes.data())->request_id();
  Reply(d, [&](flatbuffers::FlatBufferBuilder& b) { wire::BuildStats(b, info); });
}

wire::StatsInfo Engine::Snapshot(uint64_t now_ns) const {
  wire::StatsInfo info;
  info.uptime_ns = now_ns - started_ns_;
  info.datagrams_in = stats_.datagrams_in;
  info.frames_in = stats_.frames_in;
  info.frames_out = stats_.frames_out;
  info.subscribers = static_cast<uint32_t>(subscribers_.size());
  for (size_t r = 1; r < stats_.drops.size(); ++r) {
    if (stats_.drops[r]) info.drops.emplace_back(std::string(wire::DropReasonName(static_cast<DropReason>(r))), stats_.drops[r]);
  }
  auto stage = [&](const char* name, const LatencyHistogram& h) {
    info.latency.push_back({name, h.count(), h.Percentile(0.5), h.Percentile(0.9), h.Percentile(0.99), h.max()});
  };
  stage("server", stats_.server);
  stage("network_in", stats_.network_in);
  stage("source", stats_.capture);
  for (const auto& [name, s] : streams_) {
    info.streams.push_back({name, s->frames, s->earlier_gaps + s->sequence.gaps(), s->earlier_restarts + s->sequence.restarts(), s->stale,
                            static_cast<uint32_t>(s->subscribers.size())});
  }
  return info;
}

// --- Housekeeping -----------------------------------------------------------------------------------

void Engine::Tick(uint64_t now_ns) {
  const uint64_t expiry = uint64_t{config_.subscription_expiry_ms} * 1'000'000;
  std::vector<Subscriber*> expired;
  for (auto& [id, s] : subscribers_) {
    if (!s->is_static && now_ns - s->last_heard_ns > expiry) expired.push_back(s.get());
  }
  for (Subscriber* s : expired) Remove(*s);
  const uint64_t timeout = uint64_t{config_.stream_timeout_ms} * 1'000'000;
  for (auto& [name, s] : streams_) {
    if (!s->stale && now_ns - s->last_frame_ns > timeout) s->stale = true;
  }
  for (auto it = budgets_.begin(); it != budgets_.end();) {
    it = now_ns - it->second.window_start_ns > 10'000'000'000ull ? budgets_.erase(it) : std::next(it);
  }
}

void Engine::AddDestinations(uint64_t now_ns) {
  for (const Destination& d : config_.destinations) {
    Result<net::Endpoint> address = net::Endpoint::Parse(d.address);
    if (!address) continue;  // the configuration check reports it
    auto s = std::make_unique<Subscriber>();
    s->id = next_subscriber_id_++;
    s->address = *address;
    s->is_static = true;
    s->request.stream = d.stream;
    s->request.rig_name = d.rig;
    s->request.preset = d.preset;
    s->request.joint_map = d.joint_map;
    s->request.align_rest_pose = d.align_rest_pose;
    s->target = config_.rigs.at(d.rig);
    s->last_heard_ns = now_ns;
    s->stream = &StreamNamed(d.stream);
    s->stream->subscribers.push_back(s.get());
    Subscriber& ref = *s;
    subscribers_.emplace(s->id, std::move(s));
    StartBuild(ref);
  }
}

void Engine::Reconfigure(ServerConfig config, uint64_t now_ns) {
  std::vector<Subscriber*> destinations;
  for (auto& [id, s] : subscribers_) {
    if (s->is_static) destinations.push_back(s.get());
  }
  for (Subscriber* s : destinations) Remove(*s);
  config_ = std::move(config);
  outgoing_.reserve(config_.max_subscriptions + 64);
  outgoing_owner_.reserve(config_.max_subscriptions + 64);
  for (const auto& [stream, rig] : config_.stream_skeletons) {
    Stream& s = StreamNamed(stream);
    if (!s.announced) SetSkeleton(s, config_.rigs.at(rig));
  }
  // Subscribers naming a rig take its new definition.
  for (auto& [id, s] : subscribers_) {
    if (s->request.rig_name.empty()) continue;
    auto rig = config_.rigs.find(s->request.rig_name);
    if (rig != config_.rigs.end() && rig->second != s->target) {
      s->target = rig->second;
      StartBuild(*s);
    }
  }
  AddDestinations(now_ns);
}

}  // namespace animera::server
