// SPDX-License-Identifier: MIT
//
// The NatNet decoder's streams (natnet_harness.h): several skeletons and a rigid body, actors that leave and
// come back, messages dropped whole, restarts as new sessions, untracked bones, bone names and coordinates.
#include <string>
#include <vector>

#include "natnet_harness.h"

namespace animera {
namespace {

using namespace natnet_harness;

// --- Streams, sessions, restarts --------------------------------------------------------------------

TEST(NatNet, TwoSkeletonsAndARigidBodyAreThreeStreams) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  Feed(decoder, sink, Definitions({Builtin("Alice", 1), Builtin("Bob", 2)}, false, {{"Sword", 7, -1}}));
  ASSERT_EQ(sink.announcements.size(), 3u);
  EXPECT_EQ(sink.announcements[0].stream, "natnet:Sword");
  EXPECT_EQ(sink.announcements[1].stream, "natnet:Alice");
  EXPECT_EQ(sink.announcements[2].stream, "natnet:Bob");
  EXPECT_EQ(sink.skeletons[1], sink.skeletons[2]);
  EXPECT_EQ(sink.skeletons[1].size(), kNatNetBones);
  Feed(decoder, sink, Frame(10, {Posed(1, 0.1f), Posed(2, 0.2f)}, {{7, Vec3(1.0f, 2.0f, 3.0f), Quat{0.0f, 0.0f, 1.0f, 0.0f}}}));
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.poses.size(), 3u);
  EXPECT_EQ(sink.poses[0].stream, "natnet:Sword");
  EXPECT_EQ(sink.poses[0].root, Vec3(1.0f, 2.0f, 3.0f));
  EXPECT_EQ(sink.poses[1].stream, "natnet:Alice");
  EXPECT_EQ(sink.poses[2].stream, "natnet:Bob");
  // Local coordinates (positions equal the offsets): each rotation as sent, each actor its own.
  EXPECT_EQ(sink.poses[1].rotations[5], Posed(1, 0.1f).bones[5].rotation);
  EXPECT_EQ(sink.poses[2].rotations[5], Posed(2, 0.2f).bones[5].rotation);
  EXPECT_NE(sink.poses[1].session, sink.poses[2].session);
  // The sword out of the cameras' sight: its pose dropped, the skeletons' still there.
  Feed(decoder, sink, Frame(11, {Posed(1), Posed(2)}, {{7, Vec3(0.0f), kIdentityQuat, false}}));
  EXPECT_EQ(OnlyDrop(sink), DropReason::kNatNetUntracked);
  EXPECT_EQ(sink.poses.size(), 5u);
}

TEST(NatNet, AnActorThatLeavesAndComesBackGoesOnInItsSession) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  Feed(decoder, sink, Definitions({Builtin("Alice", 1), Builtin("Bob", 2)}));
  Feed(decoder, sink, Frame(10, {Posed(1), Posed(2)}));
  Feed(decoder, sink, Frame(11, {Posed(1)}));  // Bob walked out of the volume
  Feed(decoder, sink, Frame(12, {Posed(1)}));
  Feed(decoder, sink, Frame(13, {Posed(1), Posed(2)}));  // and back
  EXPECT_EQ(sink.total_drops(), 0u);
  std::vector<uint64_t> bob;
  uint64_t bob_session = 0;
  for (const auto& p : sink.poses) {
    if (p.stream != "natnet:Bob") continue;
    bob.push_back(p.sequence);
    if (bob_session == 0) bob_session = p.session;
    EXPECT_EQ(p.session, bob_session);
  }
  EXPECT_EQ(bob, (std::vector<uint64_t>{10, 13}));
}

TEST(NatNet, AMessageDroppedWholeChangesNothing) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  Feed(decoder, sink, Definitions({Builtin("Alice", 1)}));
  Feed(decoder, sink, Frame(10, {Posed(1)}));
  HandPose untracked = Posed(1);
  for (HandRecord& r : untracked.bones) r.tracked = false;
  Feed(decoder, sink, Frame(3, {untracked}));  // an earlier frame number, but no pose: no restart
  HandSkeleton two_roots = Builtin("Alice", 1);
  two_roots.bones[13].parent = 0;
  Feed(decoder, sink, Definitions({two_roots}));  // unusable: Alice stays as she was
  Feed(decoder, sink, Frame(11, {Posed(1)}));
  EXPECT_EQ(sink.dropped(DropReason::kNatNetUntracked), 1u);
  EXPECT_EQ(sink.dropped(DropReason::kBadSkeleton), 1u);
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_EQ(sink.poses[1].session, sink.poses[0].session);
  // A host that sends only what is dropped is not followed.
  Feed(decoder, sink, Frame(1, {Posed(1)}), 2'000'000, net::Endpoint::Parse("10.0.0.7:1511").value());
  EXPECT_EQ(sink.dropped(DropReason::kUnknownStream), 1u);
  EXPECT_EQ(decoder.Summary().find("natnet server 10.0.0.7"), std::string::npos) << decoder.Summary();
}

TEST(NatNet, DefinitionsOfNoSkeletonOrRigidBodyEndTheStreams) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  Feed(decoder, sink, Definitions({Builtin("Alice", 1)}));
  Feed(decoder, sink, Frame(1, {Posed(1)}));
  Feed(decoder, sink, Definitions({}));  // Motive's assets all removed
  EXPECT_EQ(sink.total_drops(), 0u);
  EXPECT_EQ(sink.announcements.size(), 1u);
  Feed(decoder, sink, Frame(2, {Posed(1)}));
  EXPECT_EQ(OnlyDrop(sink), DropReason::kUnknownStream);
  EXPECT_EQ(sink.poses.size(), 1u);
}

TEST(NatNet, UntrackedBonesKeepTheirLastTrackedValue) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  Feed(decoder, sink, Definitions({Builtin("Alice", 1)}));
  Feed(decoder, sink, Frame(1, {Posed(1, 0.1f)}));
  HandPose lost = Posed(1, 0.3f);
  lost.bones[8].tracked = false;  // LHand
  lost.bones[8].rotation = Quat{0.0f, 0.0f, 0.0f, 0.0f};  // what an untracked bone might carry
  Feed(decoder, sink, Frame(2, {lost}));
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_EQ(sink.poses[1].rotations[8], Posed(1, 0.1f).bones[8].rotation);
  EXPECT_EQ(sink.poses[1].rotations[7], Posed(1, 0.3f).bones[7].rotation);
}

TEST(NatNet, RestartsAreNewSessionsOfTheSameStreams) {
  Played motive;
  natnet::Decoder decoder;
  RecordingSink sink;
  const std::vector<Quat> pose = SomePose(0.0f);
  Feed(decoder, sink, motive.Definitions());
  Feed(decoder, sink, motive.Frame(9, pose, Vec3(0.0f)));
  Feed(decoder, sink, motive.Frame(10, pose, Vec3(0.0f)));
  Feed(decoder, sink, motive.Frame(0, pose, Vec3(0.0f)));  // the frame number goes back: Motive counts again
  // Definitions repeat: the same fingerprint and session, nothing to read again.
  Feed(decoder, sink, motive.Definitions());
  ASSERT_EQ(sink.announcements.size(), 2u);
  Feed(decoder, sink, motive.Frame(1, pose, Vec3(0.0f)));
  // A server info that differs from the last: Motive started again.
  Feed(decoder, sink, motive.Answer(std::vector<uint8_t>(natnet::ConnectRequest().begin(), natnet::ConnectRequest().end())));
  Feed(decoder, sink, motive.Frame(2, pose, Vec3(0.0f)));
  Played v41({4, 1});
  Feed(decoder, sink, v41.Answer(std::vector<uint8_t>(natnet::ConnectRequest().begin(), natnet::ConnectRequest().end())));
  Feed(decoder, sink, v41.Definitions());
  Feed(decoder, sink, v41.Frame(3, pose, Vec3(0.0f)));
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.poses.size(), 6u);
  EXPECT_EQ(sink.announcements[1].session, sink.poses[2].session);  // announced again in the new session
  EXPECT_EQ(sink.poses[0].session, sink.poses[1].session);
  EXPECT_NE(sink.poses[2].session, sink.poses[1].session);
  EXPECT_EQ(sink.poses[3].session, sink.poses[2].session);
  EXPECT_EQ(sink.poses[4].session, sink.poses[3].session);  // the first server info is no restart
  EXPECT_NE(sink.poses[5].session, sink.poses[4].session);  // another version is
  for (const auto& p : sink.poses) EXPECT_EQ(p.stream, "natnet:Performer");
  // A definition that differs (another performer's proportions): a new fingerprint and session.
  Skeleton taller = [] {
    SkeletonBuilder b("natnet");
    b.SetAxes(kNatNetAxes);
    for (const Joint& j : NatNetSkeleton().joints()) b.Add(j.name, j.parent < 0 ? "" : NatNetSkeleton()[j.parent].name, j.offset * 1.1f);
    return b.Build().value();
  }();
  emulators::Datagrams out;
  emulators::MakeNatNet(taller, {"Performer", 3}, {4, 1}).value()->Describe(out);
  Feed(decoder, sink, std::vector<uint8_t>(out[0].begin(), out[0].end()));
  const auto& last = sink.announcements.back();
  EXPECT_NE(last.session, sink.poses[5].session);
  EXPECT_NEAR(sink.skeletons.back()[0].offset.y, 0.95f * 1.1f, 1e-6);
}

TEST(NatNet, BonesNamedAfterTheirSkeletonLoseThePrefix) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  HandSkeleton prefixed = Builtin("Performer", 1);
  for (HandBone& b : prefixed.bones) b.name = "Performer_" + b.name;
  Feed(decoder, sink, Definitions({prefixed}));
  ASSERT_EQ(sink.skeletons.size(), 1u);
  EXPECT_EQ(sink.skeletons[0], NatNetSkeleton());
}

TEST(NatNet, TheCoordinatesSettingWinsOverThePositions) {
  // Global bones read as local give other rotations; the setting wins over what the positions suggest.
  Played motive;
  natnet::DecoderOptions options;
  options.coordinates = natnet::Coordinates::kLocal;
  natnet::Decoder decoder(options);
  RecordingSink sink;
  Feed(decoder, sink, motive.Definitions());
  const std::vector<Quat> pose = SomePose(1.0f);
  Feed(decoder, sink, motive.Frame(1, pose, Vec3(0.0f)));
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_FALSE(test::RotationNear(sink.poses[0].rotations[3], pose[3], 1e-3));
  EXPECT_NE(decoder.Summary().find("local coordinates"), std::string::npos);
}

}  // namespace
}  // namespace animera
