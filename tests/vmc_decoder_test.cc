// SPDX-License-Identifier: MIT
//
// VMC in without sockets, through a sink (vmc_harness.h): the decoder's skeletons and frames, when a frame
// ends, root motion, a configured skeleton's axes, and the table of senders.
#include "protocols/vmc/decoder.h"
#include "recording_sink.h"
#include "test_support.h"
#include "vmc_harness.h"

namespace animera {
namespace {

using namespace vmc_harness;

using Sink = test::RecordingSink;

void Feed(vmc::Decoder& decoder, Sink& sink, std::span<const uint8_t> bytes, uint16_t port = 39000) {
  std::vector<uint8_t> copy(bytes.begin(), bytes.end());
  Datagram d{copy, net::Endpoint::LoopbackV4(port), 1'000'000, false, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}

TEST(VmcDecoder, TheHumanoidItIsSentBecomesTheStreamsSkeleton) {
  vmc::Decoder decoder({});
  Sink sink;
  const Quat bend = FromGlm(glm::angleAxis(0.3, glm::dvec3(1, 0, 0)));
  // No UpperChest: the Neck hangs from the Chest. The Hips' position is root motion; its rest height
  // comes from the legs (the lowest bone on the ground).
  Feed(decoder, sink,
       Bundle({BonePos("Hips", Vec3(0.1f, 0.9f, 0.2f)), BonePos("Spine", Vec3(0, 0.1f, 0)), BonePos("Chest", Vec3(0, 0.15f, 0)),
               BonePos("Neck", Vec3(0, 0.2f, 0), bend), BonePos("LeftUpperLeg", Vec3(-0.1f, -0.05f, 0)),
               BonePos("LeftLowerLeg", Vec3(0, -0.4f, 0)), BonePos("LeftFoot", Vec3(0, -0.42f, 0)), kApply}));
  ASSERT_EQ(sink.skeletons.size(), 1u);
  const Skeleton& s = sink.skeletons[0];
  ASSERT_EQ(s.size(), 7u);
  EXPECT_EQ(s.axes(), kUnityAxes);
  EXPECT_EQ(s[0].name, "Hips");
  EXPECT_EQ(s[s.Find("Neck")].parent, s.Find("Chest"));
  EXPECT_EQ(s[s.Find("LeftUpperLeg")].offset, Vec3(-0.1f, -0.05f, 0));
  EXPECT_NEAR(s[0].offset.y, 0.87f, 1e-6) << "0.05 + 0.4 + 0.42 above the lowest bone";
  for (const Joint& j : s.joints()) EXPECT_EQ(j.rest_rotation, kIdentityQuat);
  ASSERT_EQ(sink.poses.size(), 1u);
  const Sink::Pose& p = sink.poses[0];
  EXPECT_EQ(p.stream, "vmc:127.0.0.1:39000");
  EXPECT_EQ(p.sequence, 1u);
  EXPECT_EQ(p.root, Vec3(0.1f, 0.9f, 0.2f));
  EXPECT_EQ(p.rotations[s.Find("Neck")], bend);
  EXPECT_EQ(sink.total_drops(), 0u);
}

TEST(VmcDecoder, BonesMissingFromAFrameKeepTheirLastValueAndNewBonesReannounce) {
  vmc::Decoder decoder({});
  Sink sink;
  const Quat a = FromGlm(glm::angleAxis(0.2, glm::dvec3(0, 0, 1))), b = FromGlm(glm::angleAxis(0.4, glm::dvec3(0, 0, 1)));
  Feed(decoder, sink, Bundle({BonePos("Hips", Vec3(0, 1, 0)), BonePos("Spine", Vec3(0, 0.1f, 0), a), kApply}));
  ASSERT_EQ(sink.poses.size(), 1u);
  // A frame with a bone fewer than the last waits for the next to begin (its Hips again), then goes out
  // with the Spine it lacked at its last value.
  Feed(decoder, sink, Bundle({BonePos("Hips", Vec3(0, 1.1f, 0)), kApply}));
  EXPECT_EQ(sink.poses.size(), 1u);
  Feed(decoder, sink, Bundle({BonePos("Hips", Vec3(0, 1.2f, 0)), BonePos("Spine", Vec3(0, 0.1f, 0), b), kApply}));
  ASSERT_EQ(sink.poses.size(), 3u);
  EXPECT_EQ(sink.poses[1].root.y, 1.1f);
  EXPECT_EQ(sink.poses[1].rotations[1], a) << "the Spine was not sent again";
  EXPECT_EQ(sink.poses[2].rotations[1], b);
  EXPECT_EQ(sink.skeletons.size(), 1u) << "a moving Hips is root motion, not a new skeleton";
  // A bone never seen before, and an offset that moved: each a new skeleton.
  Feed(decoder, sink, Bundle({BonePos("Hips", Vec3(0, 1, 0)), BonePos("Spine", Vec3(0, 0.1f, 0), a), BonePos("Chest", Vec3(0, 0.1f, 0), b), kApply}));
  Feed(decoder, sink, Bundle({BonePos("Hips", Vec3(0, 1, 0)), BonePos("Spine", Vec3(0, 0.12f, 0), a), BonePos("Chest", Vec3(0, 0.1f, 0), b), kApply}));
  Feed(decoder, sink, Bundle({BonePos("Hips", Vec3(0, 1, 0)), BonePos("Spine", Vec3(0, 0.1205f, 0), a), BonePos("Chest", Vec3(0, 0.1f, 0), b), kApply}));  // within tolerance
  EXPECT_EQ(sink.skeletons.size(), 3u);
  EXPECT_EQ(sink.skeletons[1].size(), 3u);
  EXPECT_NEAR(sink.skeletons[2][1].offset.y, 0.12f, 1e-6);
  ASSERT_EQ(sink.poses.size(), 6u);
  EXPECT_EQ(sink.poses[5].sequence, 6u);
  EXPECT_EQ(sink.poses[5].session, sink.poses[0].session);
}

// Virtual Motion Capture sends Apply before its last bundle (Root/Pos and the last bones): the frame
// waits for them, so each frame goes out whole.
TEST(VmcDecoder, AnApplyBeforeTheLastBonesWaitsForThem) {
  vmc::Decoder decoder({});
  Sink sink;
  const auto frame = [&](float y, Quat chest) {
    Feed(decoder, sink, Bundle({BonePos("Hips", Vec3(0, y, 0)), BonePos("Spine", Vec3(0, 0.1f, 0))}));
    Feed(decoder, sink, Bundle({{"/VMC/Ext/Blend/Val", "", {}}, kApply}));
    Feed(decoder, sink, Bundle({{"/VMC/Ext/Root/Pos", "root", {0, 0, y, 0, 0, 0, 1}}, BonePos("Chest", Vec3(0, 0.1f, 0), chest)}));
  };
  const Quat a = FromGlm(glm::angleAxis(0.2, glm::dvec3(1, 0, 0))), b = FromGlm(glm::angleAxis(0.5, glm::dvec3(1, 0, 0)));
  frame(1.0f, a);  // the first frame has no count yet: it goes out at Apply, without its Chest
  frame(1.1f, b);
  frame(1.2f, a);
  ASSERT_EQ(sink.poses.size(), 3u);
  EXPECT_EQ(sink.skeletons.back().size(), 3u);
  EXPECT_EQ(sink.poses[1].rotations[2], b) << "the second frame's own Chest, sent after its Apply";
  EXPECT_EQ(sink.poses[2].rotations[2], a);
  EXPECT_NEAR(sink.poses[2].root.z, 1.2f, 1e-6) << "and its own Root/Pos";
  EXPECT_NEAR(sink.poses[2].root.y, 1.2f, 1e-6);
}

TEST(VmcDecoder, WithoutApplyAFrameEndsWhenItsBonesAreBackOrABoneRepeats) {
  vmc::Decoder decoder({});
  Sink sink;
  const auto frame = [&](float y) {
    Feed(decoder, sink, Bundle({BonePos("Hips", Vec3(0, y, 0)), BonePos("Spine", Vec3(0, 0.1f, 0))}));
    Feed(decoder, sink, Bundle({BonePos("Chest", Vec3(0, 0.1f, 0))}));
  };
  frame(1.0f);
  EXPECT_TRUE(sink.poses.empty()) << "the first frame has no known end until a bone repeats";
  frame(1.1f);  // the Hips again ends the first frame; the third bone back ends the second
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_EQ(sink.poses[0].root.y, 1.0f);
  EXPECT_EQ(sink.poses[1].root.y, 1.1f);
  // A frame with a bone fewer than the last ends when a bone repeats.
  Feed(decoder, sink, Bundle({BonePos("Hips", Vec3(0, 1.2f, 0)), BonePos("Spine", Vec3(0, 0.1f, 0))}));
  EXPECT_EQ(sink.poses.size(), 2u);
  Feed(decoder, sink, Bundle({BonePos("Hips", Vec3(0, 1.3f, 0))}));
  ASSERT_EQ(sink.poses.size(), 3u);
  EXPECT_EQ(sink.poses[2].root.y, 1.2f);
}

TEST(VmcDecoder, RootPosCarriesTheHips) {
  vmc::Decoder decoder({});
  Sink sink;
  const Quat turn = FromGlm(glm::angleAxis(glm::radians(90.0), glm::dvec3(0, 1, 0)));
  Feed(decoder, sink,
       Bundle({{"/VMC/Ext/Root/Pos", "root", {1, 0, 0, turn.x, turn.y, turn.z, turn.w}}, BonePos("Hips", Vec3(0, 1, 0.5f)), kApply}));
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_NEAR(sink.poses[0].root.x, 1.5f, 1e-6) << "the root turns the Hips' 0.5 along z onto x";
  EXPECT_NEAR(sink.poses[0].root.y, 1.0f, 1e-6);
  EXPECT_NEAR(sink.poses[0].root.z, 0.0f, 1e-6);
  EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[0], turn, 1e-6));
}

TEST(VmcDecoder, AConfiguredSkeletonTakesRotationsInItsOwnAxes) {
  // The sender's model in BVH's right-handed axes: a Unity rotation comes in mirrored.
  SkeletonBuilder b("model");
  b.Add("Hips", "", Vec3(0, 90, 0));
  b.Add("Spine", "Hips", Vec3(0, 10, 0), FromGlm(glm::angleAxis(0.1, glm::dvec3(1, 0, 0))));
  auto model = std::make_shared<const Skeleton>(b.Build().value());
  vmc::Decoder decoder({"performer", model});
  Sink sink;
  const Quat turn = FromGlm(glm::angleAxis(glm::radians(-90.0), glm::dvec3(0, 1, 0)));
  Feed(decoder, sink, Bundle({BonePos("Hips", Vec3(0.5f, 1, 0), turn), BonePos("Tail", Vec3(0)), kApply}));
  ASSERT_EQ(sink.skeletons.size(), 1u);
  EXPECT_EQ(sink.skeletons[0].size(), 2u);
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_EQ(sink.poses[0].stream, "performer");
  EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[0], FromGlm(glm::angleAxis(glm::radians(90.0), glm::dvec3(0, 1, 0))), 1e-6));
  EXPECT_EQ(sink.poses[0].rotations[1], model->joints()[1].rest_rotation) << "not sent: its rest";
  EXPECT_NEAR(sink.poses[0].root.x, -50.0f, 1e-4) << "metres to centimetres, x mirrored";
  EXPECT_EQ(sink.dropped(DropReason::kVmcBone), 1u) << "Tail";
}

TEST(VmcDecoder, EachSenderIsAStreamUpToTheLimit) {
  vmc::Decoder decoder({"", nullptr, 2});
  Sink sink;
  const std::vector<uint8_t> frame = Bundle({BonePos("Hips", Vec3(0, 1, 0)), kApply});
  for (uint16_t port : {uint16_t{40001}, uint16_t{40002}, uint16_t{40003}}) Feed(decoder, sink, frame, port);
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_EQ(sink.poses[0].stream, "vmc:127.0.0.1:40001");
  EXPECT_EQ(sink.poses[1].stream, "vmc:127.0.0.1:40002");
  EXPECT_NE(sink.poses[0].session, sink.poses[1].session);
  EXPECT_EQ(sink.dropped(DropReason::kVmcSenders), 1u);
}

void FeedFrom(vmc::Decoder& decoder, Sink& sink, std::span<const uint8_t> bytes, const net::Endpoint& from) {
  std::vector<uint8_t> copy(bytes.begin(), bytes.end());
  Datagram d{copy, from, 1'000'000, false, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}

// 2000 ports of one machine, each sending frames, hold at most a quarter of the slots: a performer on
// another machine is followed at once, not after the flood has been silent for the sender timeout.
TEST(VmcDecoder, OneHostsFloodOfPortsLeavesSlotsForOtherHosts) {
  vmc::Decoder decoder({});
  Sink sink;
  const std::vector<uint8_t> frame = Bundle({BonePos("Hips", Vec3(0, 1, 0)), kApply});
  for (int port = 0; port < 2000; ++port) FeedFrom(decoder, sink, frame, net::Endpoint::LoopbackV4(static_cast<uint16_t>(20000 + port)));
  EXPECT_EQ(sink.poses.size(), 4u);
  EXPECT_EQ(sink.dropped(DropReason::kVmcSenders), 1996u);
  FeedFrom(decoder, sink, frame, net::Endpoint::Parse("127.0.0.2:39000").value());
  ASSERT_EQ(sink.poses.size(), 5u) << "the performer is followed";
  EXPECT_EQ(sink.poses.back().stream, "vmc:127.0.0.2:39000");
}

// A full table of senders that complete no frames (a bone now and then, no Apply) gives way to a
// newcomer; one of senders streaming frames does not.
TEST(VmcDecoder, SendersCompletingNoFramesGiveWayToANewcomer) {
  vmc::Decoder decoder({"", nullptr, 4});
  Sink sink;
  const auto host = [](int i) { return net::Endpoint::Parse("127.0.0." + std::to_string(10 + i) + ":39000").value(); };
  const std::vector<uint8_t> bone = Bundle({BonePos("Hips", Vec3(0, 1, 0))});
  const std::vector<uint8_t> frame = Bundle({BonePos("Hips", Vec3(0, 1, 0)), kApply});
  for (int i = 0; i < 4; ++i) FeedFrom(decoder, sink, bone, host(i));
  EXPECT_TRUE(sink.poses.empty());
  FeedFrom(decoder, sink, frame, host(4));
  ASSERT_EQ(sink.poses.size(), 1u) << "the newcomer took an idle sender's slot";
  EXPECT_EQ(sink.dropped(DropReason::kVmcSenders), 0u);
  for (int i = 5; i < 8; ++i) FeedFrom(decoder, sink, frame, host(i));
  EXPECT_EQ(sink.poses.size(), 4u);
  FeedFrom(decoder, sink, frame, host(8));
  EXPECT_EQ(sink.poses.size(), 4u) << "every slot streams: the newcomer waits";
  EXPECT_EQ(sink.dropped(DropReason::kVmcSenders), 1u);
}

}  // namespace
}  // namespace animera
