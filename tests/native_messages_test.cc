// SPDX-License-Identifier: MIT
//
// The native protocol's messages (native_test_messages.h): each built and read back bit-exact, and their
// options, defaults and refusals. Inspect's verification: native_inspect_test.cc; rotations, skeleton
// errors and drop reasons: native_checks_test.cc.
#include "native_test_messages.h"

namespace animera::native {
namespace {

using namespace wire_test;

// --- Round trips ------------------------------------------------------------------------------------

TEST(WireRoundTrip, SourceFrameFieldsAndRotationsAreBitExact) {
  const Buffer bytes = SourceFrameBytes();
  const Inspection in = InspectBytes(bytes);
  ASSERT_EQ(in.kind, MessageKind::kSourceFrame);
  ASSERT_EQ(in.drop, DropReason::kNone);
  const fb::SourceFrame* f = fb::GetSourceFrame(bytes.data());
  const SourceFrameFields want = TestFrameFields();
  EXPECT_EQ(f->stream()->string_view(), want.stream);
  EXPECT_EQ(f->sequence(), want.sequence);
  EXPECT_EQ(f->session(), want.session);
  EXPECT_EQ(f->capture_time_ns(), want.capture_time_ns);
  EXPECT_EQ(f->send_time_ns(), want.send_time_ns);
  const Vec3 root = ToVec3(f->root_position());
  EXPECT_TRUE(SameBits(root.x, want.root_position.x) && SameBits(root.y, want.root_position.y) &&
              SameBits(root.z, want.root_position.z));
  const std::vector<Quat> rotations = TestRotations();
  const std::span<const Quat> got = Rotations(*f);
  ASSERT_EQ(got.size(), rotations.size());
  EXPECT_EQ(std::memcmp(got.data(), rotations.data(), got.size_bytes()), 0);
  // Read in place: the span points into the datagram.
  EXPECT_GE(reinterpret_cast<const uint8_t*>(got.data()), bytes.data());
  EXPECT_LE(reinterpret_cast<const uint8_t*>(got.data() + got.size()), bytes.data() + bytes.size());
}

TEST(WireRoundTrip, SourceFrameWithNoRotationsVerifies) {
  flatbuffers::FlatBufferBuilder b;
  SourceFrameFields fields;
  fields.stream = "empty";
  BuildSourceFrame(b, fields, {});
  ASSERT_EQ(Inspect(Bytes(b)).drop, DropReason::kNone);
  const fb::SourceFrame* f = fb::GetSourceFrame(b.GetBufferPointer());
  EXPECT_TRUE(Rotations(*f).empty());
  EXPECT_EQ(f->sequence(), 0u);
  EXPECT_EQ(ToVec3(f->root_position()), Vec3(0.0f));
}

TEST(WireRoundTrip, BuilderIsReusable) {
  // One builder for every frame: each Build clears it first.
  flatbuffers::FlatBufferBuilder b;
  BuildSkeletonAnnouncement(b, "other", 1, TestSkeleton());
  BuildSourceFrame(b, TestFrameFields(), TestRotations());
  const std::span<const uint8_t> once = Bytes(b);
  EXPECT_EQ(Buffer(once.begin(), once.end()), SourceFrameBytes());
}

void ExpectSameSkeleton(const Skeleton& got, const Skeleton& want) {
  EXPECT_EQ(got.name(), want.name());
  EXPECT_EQ(got.axes(), want.axes());
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i) {
    SCOPED_TRACE(want[i].name);
    EXPECT_EQ(got[i].name, want[i].name);
    EXPECT_EQ(got[i].parent, want[i].parent);
    EXPECT_EQ(got[i].offset, want[i].offset);
    // ReadSkeleton renormalises through SkeletonBuilder, which may move the last bit.
    EXPECT_NEAR(got[i].rest_rotation.x, want[i].rest_rotation.x, 1e-7);
    EXPECT_NEAR(got[i].rest_rotation.y, want[i].rest_rotation.y, 1e-7);
    EXPECT_NEAR(got[i].rest_rotation.z, want[i].rest_rotation.z, 1e-7);
    EXPECT_NEAR(got[i].rest_rotation.w, want[i].rest_rotation.w, 1e-7);
  }
}

TEST(WireRoundTrip, SkeletonAnnouncementKeepsRestRotationsAxesAndOffsets) {
  const Buffer bytes = AnnouncementBytes();
  const Inspection in = InspectBytes(bytes);
  ASSERT_EQ(in.kind, MessageKind::kSkeletonAnnouncement);
  ASSERT_EQ(in.drop, DropReason::kNone);
  const fb::SkeletonAnnouncement* a = fb::GetSkeletonAnnouncement(bytes.data());
  EXPECT_EQ(a->stream()->string_view(), "mocap-1");
  EXPECT_EQ(a->session(), 42u);
  Result<Skeleton> s = ReadSkeleton(*a->skeleton(), "source 127.0.0.1:9000");
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectSameSkeleton(*s, TestSkeleton());
}

TEST(WireRoundTrip, SkeletonWithoutAxesReadsAsBvh) {
  flatbuffers::FlatBufferBuilder b;
  std::vector<flatbuffers::Offset<fb::Joint>> joints = {fb::CreateJoint(b, b.CreateString("Root"))};
  const auto skeleton = fb::CreateSkeleton(b, 0, b.CreateVector(joints), 0);
  b.Finish(fb::CreateSkeletonAnnouncement(b, b.CreateString("s"), 0, skeleton), fb::SkeletonAnnouncementIdentifier());
  ASSERT_EQ(Inspect(Bytes(b)).drop, DropReason::kNone);
  Result<Skeleton> s = ReadSkeleton(*fb::GetSkeletonAnnouncement(b.GetBufferPointer())->skeleton(), "s");
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(s->axes(), kBvhAxes);
  EXPECT_EQ((*s)[0].parent, kNoParent);
  EXPECT_EQ((*s)[0].offset, Vec3(0.0f));
  EXPECT_EQ((*s)[0].rest_rotation, kIdentityQuat);
  EXPECT_EQ(ReadAxes(nullptr), kBvhAxes);
}

TEST(WireRoundTrip, SubscriptionWithInlineSkeletonMapPresetAndOptions) {
  const Buffer bytes = SubscriptionBytes();
  const Inspection in = InspectBytes(bytes);
  ASSERT_EQ(in.kind, MessageKind::kSubscription);
  ASSERT_EQ(in.drop, DropReason::kNone);
  Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(bytes.data()), "client 127.0.0.1:5000");
  ASSERT_TRUE(r.ok()) << r.message();
  const SubscriptionRequest want = TestSubscription();
  EXPECT_EQ(r->action, want.action);
  EXPECT_EQ(r->stream, want.stream);
  EXPECT_EQ(r->request_id, want.request_id);
  EXPECT_EQ(r->character, "");
  ASSERT_TRUE(r->target.has_value());
  ExpectSameSkeleton(*r->target, *want.target);
  EXPECT_EQ(r->retarget.joint_map, want.retarget.joint_map);
  EXPECT_EQ(r->retarget.preset, want.retarget.preset);
  EXPECT_EQ(r->retarget.align_rest_pose, false);
  EXPECT_EQ(r->retarget.root_scale, 1.5);
  ASSERT_TRUE(r->retarget.target_axes.has_value());
  EXPECT_EQ(*r->retarget.target_axes, *want.retarget.target_axes);
  EXPECT_EQ(r->token, want.token);
}

TEST(WireRoundTrip, SubscriptionByRigNameKeepsDefaults) {
  SubscriptionRequest want;
  want.action = SubscriptionAction::kHeartbeat;
  want.stream = "mocap-1";
  want.request_id = 3;
  want.character = "humanik";
  flatbuffers::FlatBufferBuilder b;
  BuildSubscription(b, want);
  ASSERT_EQ(Inspect(Bytes(b)).drop, DropReason::kNone);
  Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->action, SubscriptionAction::kHeartbeat);
  EXPECT_EQ(r->character, "humanik");
  EXPECT_FALSE(r->target.has_value());
  EXPECT_EQ(r->retarget.joint_map, "");
  EXPECT_EQ(r->retarget.preset, "");
  EXPECT_TRUE(r->retarget.align_rest_pose);
  EXPECT_FALSE(r->retarget.root_scale.has_value()) << "0 on the wire: automatic";
  EXPECT_FALSE(r->retarget.target_axes.has_value());
  EXPECT_FALSE(r->retarget.contacts);
  EXPECT_TRUE(r->token.empty());
}

TEST(WireRoundTrip, SubscriptionContactsAndTheirBlendRoundTrip) {
  SubscriptionRequest want;
  want.stream = "mocap";
  want.character = "humanik";
  want.retarget.contacts = true;
  want.retarget.contact_blend_seconds = 0.25;
  flatbuffers::FlatBufferBuilder b;
  BuildSubscription(b, want);
  Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_TRUE(r->retarget.contacts);
  EXPECT_EQ(r->retarget.contact_blend_seconds, 0.25);
  // The default blend travels as 0 and reads back as the default.
  want.retarget.contact_blend_seconds = RetargetOptions{}.contact_blend_seconds;
  BuildSubscription(b, want);
  EXPECT_EQ(ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c")->retarget, want.retarget);
  // A blend out of range is refused, saying why.
  b.Clear();
  const auto stream = b.CreateString("mocap");
  b.Finish(fb::CreateSubscription(b, fb::SubscriptionAction::Subscribe, stream, 1, 0, 0, 0, 0,
                                  fb::CreateRetargetOptions(b, true, 0, 0, true, 1e9f)),
           fb::SubscriptionIdentifier());
  Result<SubscriptionRequest> bad = ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("contact_blend"), std::string::npos) << bad.message();
}

TEST(WireRoundTrip, SubscriptionDeliveryRoundTripsAndLatestIsLeftOut) {
  SubscriptionRequest want;
  want.stream = "mocap";
  want.character = "humanik";
  want.delivery = timing::ClockDelivery(144, 1.5);
  want.delivery.smooth = true;
  want.delivery.smoothing.min_cutoff_hz = 2.5;
  want.delivery.smoothing.beta = 0.25;
  flatbuffers::FlatBufferBuilder b;
  BuildSubscription(b, want);
  ASSERT_EQ(Inspect(Bytes(b)).drop, DropReason::kNone);
  Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->delivery, want.delivery);
  want.delivery = timing::PredictDelivery(0.5);
  BuildSubscription(b, want);
  EXPECT_EQ(ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c")->delivery, want.delivery);
  want.delivery = timing::PredictAutoDelivery(20);
  BuildSubscription(b, want);
  EXPECT_EQ(ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c")->delivery, want.delivery);
  want.delivery = timing::ParseDelivery("clock 50 delay 1 align realtime").value();  // a subscription's own aligned clock
  BuildSubscription(b, want);
  EXPECT_TRUE(ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c")->delivery.align_realtime);
  EXPECT_EQ(ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c")->delivery, want.delivery);
  // Latest is what an absent table means, so it is not written: an older server reads the same bytes.
  want.delivery = timing::Delivery{};
  BuildSubscription(b, want);
  EXPECT_EQ(fb::GetSubscription(b.GetBufferPointer())->delivery(), nullptr);
  EXPECT_EQ(ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c")->delivery, timing::Delivery{});
}

TEST(WireRoundTrip, AnOutOfRangeDeliveryIsRefusedSayingWhy) {
  for (const auto& [mode, rate, delay, horizon, says] :
       {std::tuple{fb::DeliveryMode::Clock, 0.0f, 1.0f, 0.0f, "clock rate"}, std::tuple{fb::DeliveryMode::Clock, 90.0f, -1.0f, 0.0f, "delay"},
        std::tuple{fb::DeliveryMode::Predict, 0.0f, 1.0f, 99.0f, "horizon"},
        std::tuple{fb::DeliveryMode::Clock, std::numeric_limits<float>::quiet_NaN(), 1.0f, 0.0f, "clock rate"},
        std::tuple{static_cast<fb::DeliveryMode>(7), 0.0f, 1.0f, 0.0f, "unknown mode 7"}}) {
    flatbuffers::FlatBufferBuilder b;
    const auto stream = b.CreateString("s");
    const auto delivery = fb::CreateDelivery(b, mode, rate, delay, horizon);
    b.Finish(fb::CreateSubscription(b, fb::SubscriptionAction::Subscribe, stream, 1, 0, 0, 0, 0, 0, 0, delivery),
             fb::SubscriptionIdentifier());
    Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "from 127.0.0.1:5");
    ASSERT_FALSE(r.ok()) << says;
    EXPECT_NE(r.message().find("from 127.0.0.1:5: delivery: "), std::string::npos) << r.message();
    EXPECT_NE(r.message().find(says), std::string::npos) << r.message();
  }
}

TEST(WireRoundTrip, SubscriptionWithoutOptionsTableUsesSchemaDefaults) {
  // A minimal client (another language) may leave options out entirely.
  flatbuffers::FlatBufferBuilder b;
  b.Finish(fb::CreateSubscription(b, fb::SubscriptionAction::Unsubscribe, b.CreateString("s"), 8),
           fb::SubscriptionIdentifier());
  ASSERT_EQ(Inspect(Bytes(b)).drop, DropReason::kNone);
  Result<SubscriptionRequest> r = ReadSubscription(*fb::GetSubscription(b.GetBufferPointer()), "c");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->action, SubscriptionAction::kUnsubscribe);
  EXPECT_EQ(r->request_id, 8u);
  EXPECT_TRUE(r->retarget.align_rest_pose);
  EXPECT_FALSE(r->retarget.root_scale.has_value()) << "0 on the wire: automatic";
  EXPECT_FALSE(r->retarget.target_axes.has_value());
}

TEST(WireRoundTrip, AckWithCoverage) {
  for (AckStatus status : {AckStatus::kOk, AckStatus::kPending, AckStatus::kError}) {
    AckInfo want = TestAck();
    want.status = status;
    flatbuffers::FlatBufferBuilder b;
    BuildSubscriptionAck(b, want);
    const Inspection in = Inspect(Bytes(b));
    ASSERT_EQ(in.kind, MessageKind::kSubscriptionAck);
    ASSERT_EQ(in.drop, DropReason::kNone);
    const AckInfo got = ReadSubscriptionAck(*fb::GetSubscriptionAck(b.GetBufferPointer()));
    EXPECT_EQ(got.stream, want.stream);
    EXPECT_EQ(got.request_id, want.request_id);
    EXPECT_EQ(got.status, status);
    EXPECT_EQ(got.message, want.message);
    EXPECT_EQ(got.mapped, want.mapped);
    EXPECT_EQ(got.target_joint_count, want.target_joint_count);
    EXPECT_EQ(got.source_joint_count, want.source_joint_count);
    EXPECT_EQ(got.unmapped_targets, want.unmapped_targets);
    EXPECT_EQ(got.unused_sources, want.unused_sources);
    EXPECT_EQ(got.coverage_report, want.coverage_report);
    EXPECT_EQ(got.target_joints, want.target_joints);
    EXPECT_EQ(got.heartbeat_interval_ms, want.heartbeat_interval_ms);
    EXPECT_EQ(got.expiry_ms, want.expiry_ms);
  }
}

TEST(WireRoundTrip, AckWithoutCoverageReadsEmpty) {
  flatbuffers::FlatBufferBuilder b;
  b.Finish(fb::CreateSubscriptionAck(b, 0, 4, fb::AckStatus::Error, b.CreateString("no rig named 'x'")),
           fb::SubscriptionAckIdentifier());
  ASSERT_EQ(Inspect(Bytes(b)).drop, DropReason::kNone);
  const AckInfo got = ReadSubscriptionAck(*fb::GetSubscriptionAck(b.GetBufferPointer()));
  EXPECT_EQ(got.stream, "");
  EXPECT_EQ(got.status, AckStatus::kError);
  EXPECT_EQ(got.message, "no rig named 'x'");
  EXPECT_EQ(got.mapped, 0u);
  EXPECT_TRUE(got.target_joints.empty());
  EXPECT_TRUE(got.unmapped_targets.empty());
}

TEST(WireRoundTrip, StatsRequest) {
  const Buffer bytes = StatsRequestBytes();
  const Inspection in = InspectBytes(bytes);
  ASSERT_EQ(in.kind, MessageKind::kStatsRequest);
  ASSERT_EQ(in.drop, DropReason::kNone);
  EXPECT_EQ(fb::GetStatsRequest(bytes.data())->request_id(), 0xabcdefu);
  const auto* token = fb::GetStatsRequest(bytes.data())->token();
  ASSERT_NE(token, nullptr);
  EXPECT_EQ(std::vector<uint8_t>(token->begin(), token->end()), kToken);
}

TEST(WireRoundTrip, Challenge) {
  const Buffer bytes = ChallengeBytes();
  const Inspection in = InspectBytes(bytes);
  ASSERT_EQ(in.kind, MessageKind::kChallenge);
  ASSERT_EQ(in.drop, DropReason::kNone);
  const fb::Challenge& c = *fb::GetChallenge(bytes.data());
  EXPECT_EQ(c.request_id(), 0x1234u);
  const std::span<const uint8_t> token = ChallengeToken(c);
  EXPECT_EQ(std::vector<uint8_t>(token.begin(), token.end()), kToken);
}

TEST(WireRoundTrip, Stats) {
  const Buffer bytes = StatsBytes();
  const Inspection in = InspectBytes(bytes);
  ASSERT_EQ(in.kind, MessageKind::kStats);
  ASSERT_EQ(in.drop, DropReason::kNone);
  const StatsInfo got = ReadStats(*fb::GetStats(bytes.data()));
  const StatsInfo want = TestStats();
  EXPECT_EQ(got.request_id, want.request_id);
  EXPECT_EQ(got.uptime_ns, want.uptime_ns);
  EXPECT_EQ(got.datagrams_in, want.datagrams_in);
  EXPECT_EQ(got.frames_in, want.frames_in);
  EXPECT_EQ(got.frames_out, want.frames_out);
  EXPECT_EQ(got.subscribers, want.subscribers);
  EXPECT_EQ(got.drops, want.drops);
  ASSERT_EQ(got.latency.size(), want.latency.size());
  for (size_t i = 0; i < got.latency.size(); ++i) {
    EXPECT_EQ(got.latency[i].stage, want.latency[i].stage);
    EXPECT_EQ(got.latency[i].count, want.latency[i].count);
    EXPECT_EQ(got.latency[i].p50_ns, want.latency[i].p50_ns);
    EXPECT_EQ(got.latency[i].p90_ns, want.latency[i].p90_ns);
    EXPECT_EQ(got.latency[i].p99_ns, want.latency[i].p99_ns);
    EXPECT_EQ(got.latency[i].max_ns, want.latency[i].max_ns);
  }
  ASSERT_EQ(got.streams.size(), want.streams.size());
  for (size_t i = 0; i < got.streams.size(); ++i) {
    EXPECT_EQ(got.streams[i].name, want.streams[i].name);
    EXPECT_EQ(got.streams[i].frames, want.streams[i].frames);
    EXPECT_EQ(got.streams[i].gaps, want.streams[i].gaps);
    EXPECT_EQ(got.streams[i].restarts, want.streams[i].restarts);
    EXPECT_EQ(got.streams[i].stale, want.streams[i].stale);
    EXPECT_EQ(got.streams[i].subscribers, want.streams[i].subscribers);
  }
}

TEST(WireRoundTrip, TargetFrameRotationsReadInPlace) {
  const Buffer bytes = TargetFrameBytes(true);
  ASSERT_EQ(InspectBytes(bytes).kind, MessageKind::kTargetFrame);
  ASSERT_EQ(InspectBytes(bytes).drop, DropReason::kNone);
  const fb::TargetFrame* f = fb::GetTargetFrame(bytes.data());
  ASSERT_EQ(Rotations(*f).size(), 2u);
  EXPECT_EQ(Rotations(*f)[1], (Quat{0.5f, 0.5f, 0.5f, 0.5f}));
  EXPECT_EQ(f->root_joint(), 0);
  EXPECT_EQ(f->retarget_generation(), 2u);
  // rotations is optional in a TargetFrame: absent reads as none.
  const Buffer bare = TargetFrameBytes(false);
  ASSERT_EQ(InspectBytes(bare).drop, DropReason::kNone);
  EXPECT_TRUE(Rotations(*fb::GetTargetFrame(bare.data())).empty());
}

}  // namespace
}  // namespace animera::native
