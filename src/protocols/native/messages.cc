// SPDX-License-Identifier: MIT
#include "protocols/native/messages.h"

#include "rig/retarget_builder.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>

namespace animera::native {
namespace {

// Limits for the verifier: our messages are shallow, and a small table budget stops a crafted buffer
// from making verification itself expensive.
constexpr flatbuffers::uoffset_t kMaxDepth = 16;
constexpr flatbuffers::uoffset_t kMaxTables = 4 * kMaxJoints + 64;

template <class Root>
bool Verify(std::span<const uint8_t> datagram, const char* identifier) {
  flatbuffers::Verifier verifier(datagram.data(), datagram.size(), kMaxDepth, kMaxTables);
  return verifier.VerifyBuffer<Root>(identifier);
}

animera::Axis ReadAxis(fb::Axis axis) {
  switch (axis) {
    case fb::Axis::PosX: return animera::Axis::kPosX;
    case fb::Axis::NegX: return animera::Axis::kNegX;
    case fb::Axis::PosY: return animera::Axis::kPosY;
    case fb::Axis::NegY: return animera::Axis::kNegY;
    case fb::Axis::PosZ: return animera::Axis::kPosZ;
    case fb::Axis::NegZ: return animera::Axis::kNegZ;
  }
  return animera::Axis::kPosY;
}

// The two enums list the axes in the same order, so conversion is a cast.
static_assert(static_cast<int>(fb::Axis::PosX) == static_cast<int>(animera::Axis::kPosX) &&
              static_cast<int>(fb::Axis::NegZ) == static_cast<int>(animera::Axis::kNegZ));
// The neutral control enums list their values in the schema's order, so writing them is a cast.
static_assert(static_cast<int>(fb::SubscriptionAction::Subscribe) == static_cast<int>(SubscriptionAction::kSubscribe) &&
              static_cast<int>(fb::SubscriptionAction::Unsubscribe) == static_cast<int>(SubscriptionAction::kUnsubscribe));
static_assert(static_cast<int>(fb::AckStatus::Ok) == static_cast<int>(AckStatus::kOk) &&
              static_cast<int>(AckStatus::kError) == static_cast<int>(AckStatus::kError));
fb::Axis WriteAxis(animera::Axis axis) { return static_cast<fb::Axis>(static_cast<int8_t>(axis)); }

std::string_view View(const flatbuffers::String* s) { return s ? std::string_view(s->data(), s->size()) : std::string_view(); }

std::vector<std::string> ReadStrings(const flatbuffers::Vector<flatbuffers::Offset<flatbuffers::String>>* v) {
  std::vector<std::string> out;
  if (v == nullptr) return out;
  for (const flatbuffers::String* s : *v) out.emplace_back(View(s));
  return out;
}

// The verifier checks only structure, so an axis convention arrives as raw enum bytes and a double.
// It is held to what ParseAxisConvention accepts from text: an unknown enum value (a newer sender),
// up and forward on one axis, or a unit that is not positive and finite would make a singular or NaN
// conversion in the retarget. Returns what is wrong, or an empty string.
std::string AxesProblem(const fb::AxisConvention* axes) {
  if (axes == nullptr) return {};
  const auto known = [](fb::Axis a) { return a >= fb::Axis::MIN && a <= fb::Axis::MAX; };
  if (!known(axes->up())) return "axis convention: unknown up axis " + std::to_string(static_cast<int>(axes->up()));
  if (!known(axes->forward())) {
    return "axis convention: unknown forward axis " + std::to_string(static_cast<int>(axes->forward()));
  }
  if (axes->handedness() < fb::Handedness::MIN || axes->handedness() > fb::Handedness::MAX) {
    return "axis convention: unknown handedness " + std::to_string(static_cast<int>(axes->handedness()));
  }
  if (static_cast<int>(axes->up()) / 2 == static_cast<int>(axes->forward()) / 2) {
    return "axis convention: up and forward must be different axes";
  }
  const double units = axes->units_per_meter();
  if (!(units > 0) || !std::isfinite(units)) {
    return "axis convention: units_per_meter must be positive and finite, not " + std::to_string(units);
  }
  return {};
}

}  // namespace

Inspection Inspect(std::span<const uint8_t> datagram) {
  if (datagram.empty()) return {MessageKind::kUnknown, DropReason::kEmpty};
  // A root offset, then the 4-byte identifier.
  if (datagram.size() < 8) return {MessageKind::kUnknown, DropReason::kTooShort};
  if (datagram.size() > kMaxDatagram) return {MessageKind::kUnknown, DropReason::kTooLarge};
  const char* id = reinterpret_cast<const char*>(datagram.data()) + 4;
  struct Known {
    const char* identifier;
    MessageKind kind;
    bool (*verify)(std::span<const uint8_t>, const char*);
  };
  static const Known kKnown[] = {
      {fb::SourceFrameIdentifier(), MessageKind::kSourceFrame, Verify<fb::SourceFrame>},
      {fb::SkeletonAnnouncementIdentifier(), MessageKind::kSkeletonAnnouncement, Verify<fb::SkeletonAnnouncement>},
      {fb::SubscriptionIdentifier(), MessageKind::kSubscription, Verify<fb::Subscription>},
      {fb::SubscriptionAckIdentifier(), MessageKind::kSubscriptionAck, Verify<fb::SubscriptionAck>},
      {fb::TargetFrameIdentifier(), MessageKind::kTargetFrame, Verify<fb::TargetFrame>},
      {fb::StatsRequestIdentifier(), MessageKind::kStatsRequest, Verify<fb::StatsRequest>},
      {fb::StatsIdentifier(), MessageKind::kStats, Verify<fb::Stats>},
      {fb::ChallengeIdentifier(), MessageKind::kChallenge, Verify<fb::Challenge>},
      {fb::OutputDescriptionIdentifier(), MessageKind::kOutputDescription, Verify<fb::OutputDescription>},
  };
  for (const Known& k : kKnown) {
    if (std::memcmp(id, k.identifier, 4) != 0) continue;
    if (!k.verify(datagram, k.identifier)) return {k.kind, DropReason::kMalformed};
    return {k.kind, DropReason::kNone};
  }
  return {MessageKind::kUnknown, DropReason::kUnknownIdentifier};
}

namespace {

// The fields of fb::Subscription that say what it is, who it is for and whether its sender is proven,
// verified as the generated Verify does, without the skeleton, map and options.
struct SubscriptionHeader : private flatbuffers::Table {
  bool Verify(flatbuffers::Verifier& v) const {
    using S = fb::Subscription;
    return VerifyTableStart(v) && VerifyField<int8_t>(v, S::VT_ACTION, 1) && VerifyOffsetRequired(v, S::VT_STREAM) &&
           v.VerifyString(GetPointer<const flatbuffers::String*>(S::VT_STREAM)) && VerifyField<uint64_t>(v, S::VT_REQUEST_ID, 8) &&
           VerifyOffset(v, S::VT_TOKEN) && v.VerifyVector(GetPointer<const flatbuffers::Vector<uint8_t>*>(S::VT_TOKEN)) && v.EndTable();
  }
};

}  // namespace

DropReason InspectSubscriptionHeader(std::span<const uint8_t> datagram) {
  if (datagram.empty()) return DropReason::kEmpty;
  if (datagram.size() < 8) return DropReason::kTooShort;
  if (datagram.size() > kMaxDatagram) return DropReason::kTooLarge;
  flatbuffers::Verifier verifier(datagram.data(), datagram.size(), kMaxDepth, kMaxTables);
  return verifier.VerifyBuffer<SubscriptionHeader>(fb::SubscriptionIdentifier()) ? DropReason::kNone : DropReason::kMalformed;
}

void BuildSourceFrame(flatbuffers::FlatBufferBuilder& builder, const SourceFrameFields& fields,
                      std::span<const animera::Quat> rotations, const std::optional<animera::timing::Timecode>& timecode) {
  builder.Clear();
  const auto stream = builder.CreateString(fields.stream.data(), fields.stream.size());
  fb::Quat* out = nullptr;
  const auto vector = builder.CreateUninitializedVectorOfStructs<fb::Quat>(rotations.size(), &out);
  if (!rotations.empty()) std::memcpy(static_cast<void*>(out), rotations.data(), rotations.size_bytes());
  fb::SourceFrameBuilder frame(builder);
  frame.add_stream(stream);
  frame.add_sequence(fields.sequence);
  frame.add_session(fields.session);
  frame.add_capture_time_ns(fields.capture_time_ns);
  frame.add_send_time_ns(fields.send_time_ns);
  frame.add_rotations(vector);
  const fb::Vec3 root(fields.root_position.x, fields.root_position.y, fields.root_position.z);
  frame.add_root_position(&root);
  if (timecode) {
    const fb::Timecode wire = ToWire(*timecode);
    frame.add_timecode(&wire);
  }
  builder.Finish(frame.Finish(), fb::SourceFrameIdentifier());
}

flatbuffers::Offset<fb::AxisConvention> WriteAxes(flatbuffers::FlatBufferBuilder& builder,
                                                    const animera::AxisConvention& axes) {
  return fb::CreateAxisConvention(builder, WriteAxis(axes.up), WriteAxis(axes.forward),
                              axes.handedness == animera::Handedness::kLeft ? fb::Handedness::Left
                                                                            : fb::Handedness::Right,
                              axes.units_per_meter);
}

animera::AxisConvention ReadAxes(const fb::AxisConvention* axes) {
  if (axes == nullptr) return kBvhAxes;
  animera::AxisConvention a;
  a.up = ReadAxis(axes->up());
  a.forward = ReadAxis(axes->forward());
  a.handedness = axes->handedness() == fb::Handedness::Left ? animera::Handedness::kLeft : animera::Handedness::kRight;
  a.units_per_meter = axes->units_per_meter();
  return a;
}

flatbuffers::Offset<fb::Skeleton> WriteSkeleton(flatbuffers::FlatBufferBuilder& builder,
                                                  const animera::Skeleton& skeleton) {
  std::vector<flatbuffers::Offset<fb::Joint>> joints;
  joints.reserve(skeleton.size());
  for (const animera::Joint& j : skeleton.joints()) {
    const auto name = builder.CreateString(j.name);
    const fb::Vec3 offset(j.offset.x, j.offset.y, j.offset.z);
    const fb::Quat rest(j.rest_rotation.x, j.rest_rotation.y, j.rest_rotation.z, j.rest_rotation.w);
    const fb::Vec3 end = j.end_site ? fb::Vec3(j.end_site->x, j.end_site->y, j.end_site->z) : fb::Vec3();
    joints.push_back(fb::CreateJoint(builder, name, j.parent, &offset, &rest, j.end_site ? &end : nullptr));
  }
  const auto vector = builder.CreateVector(joints);
  const auto name = builder.CreateString(skeleton.name());
  const auto axes = WriteAxes(builder, skeleton.axes());
  return fb::CreateSkeleton(builder, name, vector, axes);
}

Result<animera::Skeleton> ReadSkeleton(const fb::Skeleton& skeleton, const std::string& where) {
  if (skeleton.joints()->size() > kMaxJoints) {
    return MakeError(where + ": skeleton has " + std::to_string(skeleton.joints()->size()) + " joints; at most " +
                     std::to_string(kMaxJoints) + " are accepted");
  }
  if (const std::string problem = AxesProblem(skeleton.axes()); !problem.empty()) return MakeError(where + ": " + problem);
  SkeletonBuilder builder(std::string(View(skeleton.name())));
  builder.SetAxes(ReadAxes(skeleton.axes()));
  for (const fb::Joint* j : *skeleton.joints()) {
    animera::Joint joint;
    joint.name = std::string(View(j->name()));
    joint.parent = j->parent();
    joint.offset = ToVec3(j->offset());
    if (const fb::Quat* r = j->rest_rotation()) joint.rest_rotation = animera::Quat{r->x(), r->y(), r->z(), r->w()};
    if (const fb::Vec3* e = j->end_site()) joint.end_site = ToVec3(e);
    builder.Add(std::move(joint));
  }
  return builder.Build(where);
}

void BuildSkeletonAnnouncement(flatbuffers::FlatBufferBuilder& builder, std::string_view stream, uint64_t session,
                               const animera::Skeleton& skeleton) {
  builder.Clear();
  const auto name = builder.CreateString(stream.data(), stream.size());
  const auto body = WriteSkeleton(builder, skeleton);
  builder.Finish(fb::CreateSkeletonAnnouncement(builder, name, session, body), fb::SkeletonAnnouncementIdentifier());
}

void BuildSubscription(flatbuffers::FlatBufferBuilder& builder, const SubscriptionRequest& r) {
  builder.Clear();
  const auto stream = builder.CreateString(r.stream);
  const auto character = r.character.empty() ? 0 : builder.CreateString(r.character);
  const auto target = r.target ? WriteSkeleton(builder, *r.target) : 0;
  const RetargetOptions& o = r.retarget;
  const auto map = o.joint_map.empty() ? 0 : builder.CreateString(o.joint_map);
  const auto preset = o.preset.empty() ? 0 : builder.CreateString(o.preset);
  const auto axes = o.target_axes ? WriteAxes(builder, *o.target_axes) : 0;
  // 0 on the wire: the hip-height ratio.
  const auto options =
      fb::CreateRetargetOptions(builder, o.align_rest_pose, static_cast<float>(o.root_scale.value_or(0.0)), axes, o.contacts,
                                o.contact_blend_seconds == RetargetOptions{}.contact_blend_seconds ? 0.0f
                                                                                                   : static_cast<float>(o.contact_blend_seconds));
  const auto token = r.token.empty() ? 0 : builder.CreateVector(r.token);
  // Latest, unsmoothed, is what an absent field means: it is left out, and older servers see the same bytes.
  const timing::Delivery& d = r.delivery;
  const auto delivery = d == timing::Delivery{}
                            ? 0
                            : fb::CreateDelivery(builder, static_cast<fb::DeliveryMode>(d.mode), static_cast<float>(d.rate_hz),
                                                 static_cast<float>(d.delay_frames), static_cast<float>(d.horizon_frames), d.smooth,
                                                 static_cast<float>(d.smoothing.min_cutoff_hz), static_cast<float>(d.smoothing.beta),
                                                 d.horizon_auto, static_cast<float>(d.display_latency_ms), d.align_realtime);
  builder.Finish(fb::CreateSubscription(builder, static_cast<fb::SubscriptionAction>(r.action), stream, r.request_id, character,
                                        target, map, preset, options, token, delivery),
                 fb::SubscriptionIdentifier());
}

Result<SubscriptionDatagrams> BuildSubscriptionDatagrams(SubscriptionRequest request, const std::string& where) {
  // A random id tells this subscription's acks from an earlier run's on the same port.
  std::random_device device;
  while (request.request_id == 0) request.request_id = (static_cast<uint64_t>(device()) << 32) ^ device();
  const auto copy = [](const flatbuffers::FlatBufferBuilder& builder) {
    const std::span<const uint8_t> b = Bytes(builder);
    return std::vector<uint8_t>(b.begin(), b.end());
  };
  SubscriptionDatagrams out;
  out.request_id = request.request_id;
  flatbuffers::FlatBufferBuilder builder;
  request.action = SubscriptionAction::kSubscribe;
  BuildSubscription(builder, request);
  out.subscribe = copy(builder);
  if (out.subscribe.size() > kMaxDatagram) {
    return MakeError(where + ": the subscription takes " + std::to_string(out.subscribe.size()) +
                     " bytes, more than one datagram (" + std::to_string(kMaxDatagram) + ")");
  }
  SubscriptionRequest control;
  control.stream = request.stream;
  control.request_id = request.request_id;
  control.token = request.token;
  control.action = SubscriptionAction::kHeartbeat;
  BuildSubscription(builder, control);
  out.heartbeat = copy(builder);
  control.action = SubscriptionAction::kUnsubscribe;
  BuildSubscription(builder, control);
  out.unsubscribe = copy(builder);
  return out;
}

namespace {

Result<timing::Delivery> ReadDelivery(const fb::Delivery& d) {
  // Through the same words a configuration file spells, so both are checked by one rule.
  std::string words;
  char number[32];
  const auto add = [&](const char* word, float value) {
    std::snprintf(number, sizeof number, " %.9g", static_cast<double>(value));
    words += word;
    words += number;
  };
  switch (d.mode()) {
    case fb::DeliveryMode::Latest: words = "latest"; break;
    case fb::DeliveryMode::Clock:
      add("clock", d.rate_hz());
      add(" delay", d.delay_frames());
      if (d.align_realtime()) words += " align realtime";
      break;
    case fb::DeliveryMode::Predict:
      if (d.horizon_auto()) {
        add("predict auto display", d.display_latency_ms());
      } else {
        add("predict", d.horizon_frames());
      }
      break;
    default: return MakeError("unknown mode " + std::to_string(static_cast<int>(d.mode())));
  }
  if (d.smooth()) {
    add(" smooth", d.smooth_min_cutoff_hz());
    std::snprintf(number, sizeof number, " %.9g", static_cast<double>(d.smooth_beta()));
    words += number;
  }
  return timing::ParseDelivery(words);
}

}  // namespace

Result<SubscriptionRequest> ReadSubscription(const fb::Subscription& s, const std::string& where) {
  SubscriptionRequest r;
  switch (s.action()) {
    case fb::SubscriptionAction::Subscribe: r.action = SubscriptionAction::kSubscribe; break;
    case fb::SubscriptionAction::Heartbeat: r.action = SubscriptionAction::kHeartbeat; break;
    case fb::SubscriptionAction::Unsubscribe: r.action = SubscriptionAction::kUnsubscribe; break;
    default: return MakeError(where + ": unknown subscription action " + std::to_string(static_cast<int>(s.action())));
  }
  r.stream = std::string(View(s.stream()));
  r.request_id = s.request_id();
  if (s.token() != nullptr) r.token.assign(s.token()->begin(), s.token()->end());
  r.character = std::string(View(s.character()));
  if (s.target() != nullptr) {
    Result<animera::Skeleton> target = ReadSkeleton(*s.target(), where);
    if (!target) return target.error();
    r.target = std::move(*target);
  }
  r.retarget.joint_map = std::string(View(s.joint_map()));
  r.retarget.preset = std::string(View(s.preset()));
  if (const fb::RetargetOptions* o = s.options()) {
    r.retarget.align_rest_pose = o->align_rest_pose();
    const float root_scale = o->root_scale();
    // 0 asks for the hip-height ratio; NaN, infinity or a huge factor would reach every root position sent.
    if (!std::isfinite(root_scale) || root_scale < 0 || root_scale > kMaxRootScale) {
      return MakeError(where + ": root_scale must be from 0 (automatic) to " + std::to_string(static_cast<int>(kMaxRootScale)) +
                       ", not " + std::to_string(root_scale));
    }
    if (root_scale > 0) r.retarget.root_scale = root_scale;
    if (const std::string problem = AxesProblem(o->target_axes()); !problem.empty()) {
      return MakeError(where + ": target axes: " + problem);
    }
    if (o->target_axes() != nullptr) r.retarget.target_axes = ReadAxes(o->target_axes());
    r.retarget.contacts = o->contacts();
    const float blend = o->contact_blend();
    if (!std::isfinite(blend) || blend < 0 || blend > kMaxContactBlendSeconds) {
      return MakeError(where + ": contact_blend must be from 0 (the default) to " + std::to_string(static_cast<int>(kMaxContactBlendSeconds)) +
                       " seconds, not " + std::to_string(blend));
    }
    if (blend > 0) r.retarget.contact_blend_seconds = blend;
  }
  if (const fb::Delivery* d = s.delivery()) {
    Result<timing::Delivery> delivery = ReadDelivery(*d);
    if (!delivery) return MakeError(where + ": delivery: " + delivery.message());
    r.delivery = *delivery;
  }
  return r;
}

void BuildSubscriptionAck(flatbuffers::FlatBufferBuilder& builder, const AckInfo& a) {
  builder.Clear();
  const auto stream = builder.CreateString(a.stream);
  const auto message = builder.CreateString(a.message);
  const auto unmapped = builder.CreateVectorOfStrings(a.unmapped_targets);
  const auto unused = builder.CreateVectorOfStrings(a.unused_sources);
  const auto report = builder.CreateString(a.coverage_report);
  const auto coverage = fb::CreateCoverage(builder, a.mapped, a.target_joint_count, a.source_joint_count, unmapped, unused, report);
  const auto joints = builder.CreateVectorOfStrings(a.target_joints);
  builder.Finish(fb::CreateSubscriptionAck(builder, stream, a.request_id, static_cast<fb::AckStatus>(a.status), message, coverage, joints,
                                       a.heartbeat_interval_ms, a.expiry_ms, a.retry_after_ms),
                 fb::SubscriptionAckIdentifier());
}

AckInfo ReadSubscriptionAck(const fb::SubscriptionAck& s) {
  AckInfo a;
  a.stream = std::string(View(s.stream()));
  a.request_id = s.request_id();
  a.status = s.status() == fb::AckStatus::Ok        ? AckStatus::kOk
             : s.status() == fb::AckStatus::Pending ? AckStatus::kPending
                                                    : AckStatus::kError;
  a.message = std::string(View(s.message()));
  if (const fb::Coverage* c = s.coverage()) {
    a.mapped = c->mapped();
    a.target_joint_count = c->target_joints();
    a.source_joint_count = c->source_joints();
    a.unmapped_targets = ReadStrings(c->unmapped_targets());
    a.unused_sources = ReadStrings(c->unused_sources());
    a.coverage_report = std::string(View(c->report()));
  }
  a.target_joints = ReadStrings(s.target_joints());
  a.heartbeat_interval_ms = s.heartbeat_interval_ms();
  a.expiry_ms = s.expiry_ms();
  a.retry_after_ms = s.retry_after_ms();
  return a;
}

void BuildStatsRequest(flatbuffers::FlatBufferBuilder& builder, uint64_t request_id, std::span<const uint8_t> token) {
  builder.Clear();
  const auto t = token.empty() ? 0 : builder.CreateVector(token.data(), token.size());
  builder.Finish(fb::CreateStatsRequest(builder, request_id, t), fb::StatsRequestIdentifier());
}

void BuildChallenge(flatbuffers::FlatBufferBuilder& builder, uint64_t request_id, std::span<const uint8_t> token) {
  builder.Clear();
  const auto t = builder.CreateVector(token.data(), token.size());
  builder.Finish(fb::CreateChallenge(builder, request_id, t), fb::ChallengeIdentifier());
}

void BuildStats(flatbuffers::FlatBufferBuilder& builder, const StatsInfo& s) {
  builder.Clear();
  std::vector<flatbuffers::Offset<fb::DropCount>> drops;
  for (const auto& [reason, count] : s.drops) drops.push_back(fb::CreateDropCount(builder, builder.CreateString(reason), count));
  std::vector<flatbuffers::Offset<fb::StageLatency>> latency;
  for (const StageLatencyInfo& l : s.latency) {
    latency.push_back(fb::CreateStageLatency(builder, builder.CreateString(l.stage), l.count, l.p50_ns, l.p90_ns, l.p99_ns, l.max_ns));
  }
  std::vector<flatbuffers::Offset<fb::StreamStats>> streams;
  for (const StreamInfo& st : s.streams) {
    streams.push_back(fb::CreateStreamStats(builder, builder.CreateString(st.name), st.frames, st.gaps, st.restarts, st.stale,
                                        st.subscribers));
  }
  const auto d = builder.CreateVector(drops);
  const auto l = builder.CreateVector(latency);
  const auto st = builder.CreateVector(streams);
  builder.Finish(fb::CreateStats(builder, s.request_id, s.uptime_ns, s.datagrams_in, s.frames_in, s.frames_out, s.subscribers, d, l, st, s.outputs,
                                 s.streams_total),
                 fb::StatsIdentifier());
}

StatsInfo ReadStats(const fb::Stats& s) {
  StatsInfo out;
  out.request_id = s.request_id();
  out.uptime_ns = s.uptime_ns();
  out.datagrams_in = s.datagrams_in();
  out.frames_in = s.frames_in();
  out.frames_out = s.frames_out();
  out.subscribers = s.subscribers();
  out.outputs = s.outputs();
  out.streams_total = s.streams_total();
  if (s.drops()) {
    for (const fb::DropCount* d : *s.drops()) out.drops.emplace_back(std::string(View(d->reason())), d->count());
  }
  if (s.latency()) {
    for (const fb::StageLatency* l : *s.latency()) {
      out.latency.push_back({std::string(View(l->stage())), l->count(), l->p50_ns(), l->p90_ns(), l->p99_ns(), l->max_ns()});
    }
  }
  if (s.streams()) {
    for (const fb::StreamStats* st : *s.streams()) {
      out.streams.push_back({std::string(View(st->name())), st->frames(), st->gaps(), st->restarts(), st->stale(), st->subscribers()});
    }
  }
  return out;
}

}  // namespace animera::native
