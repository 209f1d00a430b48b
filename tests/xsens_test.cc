// SPDX-License-Identifier: MIT
//
// The Xsens MVN decoder (xsens_harness.h): the built-in character is MVN's body model, emulated and
// hand-built samples decoded without allocating, units, Unity poses, fingers and props, and the listener's
// and emulator's settings. Drops and split samples: xsens_drops_test.cc; restarts and several characters:
// xsens_streams_test.cc.
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "allocation_counter.h"
#include "math/axes.h"
#include "protocols/registry/listeners.h"
#include "xsens_harness.h"

namespace animera {
namespace {

using namespace xsens_harness;

TEST(Xsens, TheBuiltInCharacterIsMvnsBodyModel) {
  const Skeleton& s = XsensSkeleton();
  ASSERT_EQ(s.size(), 23u);
  EXPECT_EQ(s.name(), "xsens");
  EXPECT_EQ(s.axes(), kXsensAxes);
  const char* names[] = {"Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head", "RightShoulder", "RightUpperArm", "RightForeArm",
                         "RightHand", "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand", "RightUpperLeg",
                         "RightLowerLeg", "RightFoot", "RightToe", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToe"};
  const int parents[] = {-1, 0, 1, 2, 3, 4, 5, 4, 7, 8, 9, 4, 11, 12, 13, 0, 15, 16, 17, 0, 19, 20, 21};
  for (size_t j = 0; j < s.size(); ++j) {
    EXPECT_EQ(s[j].name, names[j]);
    EXPECT_EQ(s[j].parent, parents[j]) << names[j];
    EXPECT_EQ(s[j].rest_rotation, kIdentityQuat) << names[j];
  }
  // Z up, X forward, the left side at +Y: the pelvis origin at 0.932 m, the toe tips on the floor.
  const RestPose rest = ComputeRestPose(s);
  EXPECT_NEAR(rest.world_position[0].z, 0.932, 1e-3);
  EXPECT_GT(rest.world_position[s.Find("LeftHand")].y, 0.7);
  EXPECT_LT(rest.world_position[s.Find("RightHand")].y, -0.7);
  EXPECT_GT(rest.world_position[s.Find("LeftToe")].x, 0.1);
  EXPECT_NEAR(rest.world_position[s.Find("LeftToe")].z + s[s.Find("LeftToe")].end_site->z, 0.0, 1e-9);
  EXPECT_NEAR(rest.world_position[s.Find("Head")].z + s[s.Find("Head")].end_site->z, 1.80, 5e-3);
  // The origins lie on the 1/1024 m grid.
  for (const glm::dvec3& p : rest.world_position) {
    for (int a = 0; a < 3; ++a) EXPECT_EQ(p[a] * 1024, std::round(p[a] * 1024));
  }
  // With gloves: the same body and 40 finger segments, the thumbs' metacarpals on the carpus.
  const Skeleton& gloved = XsensSkeletonWithFingers();
  ASSERT_EQ(gloved.size(), 63u);
  for (size_t j = 0; j < 23; ++j) EXPECT_EQ(gloved[j].offset, s[j].offset);
  EXPECT_EQ(gloved[23].name, "LeftCarpus");
  EXPECT_EQ(gloved[gloved.Find("LeftFirstMC")].parent, gloved.Find("LeftCarpus"));
  EXPECT_EQ(gloved[gloved.Find("RightFifthDP")].parent, gloved.Find("RightFifthMP"));
  EXPECT_EQ(gloved[gloved.Find("RightSecondMC")].parent, gloved.Find("RightHand"));
  EXPECT_GT(ComputeRestPose(gloved).world_position[gloved.Find("LeftThirdDP")].y, 0.9);
}

TEST(Xsens, EmulatedStreamDecodesToTheBuiltInCharacterAndItsRotations) {
  Emulated mvn(XsensSkeleton(), {}, 3);
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, mvn.Describe());
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_FALSE(sink.announcements.empty());
  for (const auto& a : sink.announcements) EXPECT_EQ(a.stream, "xsens:Performer");
  EXPECT_EQ(sink.skeletons.back(), XsensSkeleton());  // bit for bit, end sites included
  const std::vector<Quat> rotations = SomeRotations(23);
  Feed(decoder, sink, mvn.Whole(41, rotations, Vec3(0.5f, -2.0f, 0.9f)));
  ASSERT_EQ(sink.poses.size(), 1u);
  const RecordingSink::Pose& pose = sink.poses[0];
  EXPECT_EQ(pose.stream, "xsens:Performer");
  EXPECT_EQ(pose.sequence, 41u);
  EXPECT_EQ(pose.capture_time_ns, 41 * 16'666'667 / 1'000'000 * 1'000'000u);
  EXPECT_EQ(pose.root, Vec3(0.5f, -2.0f, 0.9f));
  ASSERT_EQ(pose.rotations.size(), 23u);
  for (size_t j = 0; j < 23; ++j) EXPECT_TRUE(test::RotationNear(pose.rotations[j], rotations[j], 2e-6)) << j;
  // The meta data and T-pose repeat: the same fingerprint, so the engine reads nothing again.
  FeedAll(decoder, sink, mvn.Describe());
  for (const auto& a : sink.announcements) EXPECT_EQ(a.fingerprint, sink.announcements[0].fingerprint);
  EXPECT_EQ(sink.total_drops(), 0u);
}

TEST(Xsens, HandBuiltGlobalRotationsBecomeLocalOnes) {
  // The Pelvis turned 90 degrees about Z (up), L5 (its child) turned 90 degrees about X in the world:
  // L5's local rotation is the Pelvis' inverse times its own. Quaternions are w, x, y, z on the wire.
  const float h = std::sqrt(0.5f);
  Writer w;
  for (int id = 1; id <= 23; ++id) {
    if (id == 1) w.Item(id, Vec3(1.0f, 2.0f, 0.9f), h, 0, 0, h);
    else if (id == 2) w.Item(id, Vec3(1.0f, 2.0f, 1.0f), h, h, 0, 0);
    else w.Item(id, Vec3(0.0f), h, 0, 0, h);  // the rest turned with the Pelvis: locally still
  }
  HeaderFields f;
  f.items = 23;
  f.sample = 7;
  f.time_ms = 1234;
  xsens::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, Mxtp(f, w.b));
  ASSERT_EQ(sink.poses.size(), 1u);
  const RecordingSink::Pose& p = sink.poses[0];
  EXPECT_EQ(p.stream, "xsens:0");
  EXPECT_EQ(p.capture_time_ns, 1'234'000'000u);
  EXPECT_EQ(p.root, Vec3(1.0f, 2.0f, 0.9f));
  EXPECT_TRUE(test::RotationNear(p.rotations[0], Quat{0, 0, h, h}, 1e-6));
  const Quat pelvis{0, 0, h, h}, l5{h, 0, 0, h}, inverse_l5{-h, 0, 0, h};
  EXPECT_TRUE(test::RotationNear(p.rotations[1], Quat{0, 0, -h, h} * l5, 1e-6));
  // L5's X axis is the world's X: seen from the Pelvis, turned a quarter about Z, it is -Y.
  EXPECT_NEAR(glm::length(Rotate(pelvis, Vec3(0.0f, -1.0f, 0.0f)) - Vec3(1.0f, 0.0f, 0.0f)), 0.0f, 1e-6);
  EXPECT_NEAR(glm::length(Rotate(p.rotations[1], Vec3(1.0f, 0.0f, 0.0f)) - Vec3(0.0f, -1.0f, 0.0f)), 0.0f, 1e-6);
  EXPECT_TRUE(test::RotationNear(p.rotations[2], inverse_l5 * pelvis, 1e-6));  // L3, turned with the Pelvis, under L5
  EXPECT_TRUE(test::RotationNear(p.rotations[5], kIdentityQuat, 1e-6));        // Neck under T8, both turned alike
  // Before any T-pose: the built-in one.
  ASSERT_EQ(sink.skeletons.size(), 1u);
  EXPECT_EQ(sink.skeletons[0], XsensSkeleton());
}

TEST(Xsens, DecodingASampleAllocatesNothing) {
  Emulated mvn;
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, mvn.Describe());
  Bytes whole = mvn.Whole(0, SomeRotations(23));
  std::vector<Bytes> split = Emulated(XsensSkeleton(), {10, false, false}).Frame(0, SomeRotations(23), Vec3(0.0f, 0.0f, 0.9f));
  ASSERT_EQ(split.size(), 3u);
  FeedAll(decoder, sink, split);  // the split character's first sample
  struct CountingSink final : IngressSink {
    uint64_t poses = 0, announcements = 0, drops = 0;
    void OnPose(SourcePose&, const Datagram&) override { ++poses; }
    void OnSkeleton(const SkeletonAnnouncement&, const Datagram&) override { ++announcements; }
    void OnControl(const ControlRequest&, const Datagram&) override {}
    void OnDrop(DropReason) override { ++drops; }
  } counting;
  const uint64_t before = test::Allocations();
  for (uint32_t n = 1; n <= 100; ++n) {
    // A second each: every pose is announced again too.
    Datagram d{whole, net::Endpoint::LoopbackV4(50000), 1'000'000 + uint64_t{n} * 1'000'000'000, false, 0};
    for (int b = 0; b < 4; ++b) whole[6 + b] = static_cast<uint8_t>(n >> (24 - 8 * b));
    decoder.Decode(d, counting);
    for (Bytes& part : split) {
      for (int b = 0; b < 4; ++b) part[6 + b] = static_cast<uint8_t>(n >> (24 - 8 * b));
      Datagram p{part, net::Endpoint::LoopbackV4(50000), d.receive_ns, false, 0};
      decoder.Decode(p, counting);
    }
  }
  EXPECT_EQ(test::Allocations(), before);
  EXPECT_EQ(counting.poses, 200u);
  EXPECT_EQ(counting.announcements, 100u);
  EXPECT_EQ(counting.drops, 0u);
}

TEST(Xsens, CentimetresAreTakenForWhatTheyAre) {
  emulators::XsensStreamOptions cm;
  cm.centimetres = true;
  const std::vector<Quat> rotations = SomeRotations(23);
  for (const bool described : {true, false}) {
    Emulated mvn(XsensSkeleton(), cm);
    xsens::Decoder decoder;
    RecordingSink sink;
    if (described) FeedAll(decoder, sink, mvn.Describe());  // judged by the T-pose, else by the first pose
    Feed(decoder, sink, mvn.Whole(1, rotations, Vec3(0.0f, 0.0f, 0.932f)));
    ASSERT_EQ(sink.poses.size(), 1u);
    const Skeleton& s = sink.skeletons.back();
    EXPECT_EQ(s.axes().units_per_meter, 100.0) << described;
    for (size_t j = 0; j < 23; ++j) EXPECT_NEAR(glm::length(s[j].offset - XsensSkeleton()[j].offset * 100.0f), 0.0f, 1e-4) << j;
    EXPECT_NEAR(sink.poses[0].root.z, 93.2f, 1e-4);
    for (size_t j = 0; j < 23; ++j) EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[j], rotations[j], 2e-6));
  }
  // Metres are judged metres; the listener's unit is taken as said.
  Emulated metres;
  xsens::Decoder judged;
  RecordingSink sink;
  FeedAll(judged, sink, metres.Describe());
  EXPECT_EQ(sink.skeletons.back().axes().units_per_meter, 1.0);
  xsens::DecoderOptions said;
  said.units_per_meter = 100.0;
  xsens::Decoder told(said);
  FeedAll(told, sink, metres.Describe());
  EXPECT_EQ(sink.skeletons.back().axes().units_per_meter, 100.0);
}

// World positions of a skeleton's joints in a pose, in metres in MVN's axes.
std::vector<glm::dvec3> WorldPositions(const Skeleton& s, const std::vector<Quat>& local, Vec3 root) {
  const glm::dmat3 to_mvn = ConversionMatrix(s.axes(), AxisConvention{Axis::kPosZ, Axis::kPosX, Handedness::kRight, 1.0});
  std::vector<glm::dquat> world(s.size());
  std::vector<glm::dvec3> position(s.size());
  for (size_t j = 0; j < s.size(); ++j) {
    const int p = s[j].parent;
    world[j] = (p < 0 ? glm::dquat(1, 0, 0, 0) : world[static_cast<size_t>(p)]) * ToGlmD(local[j]);
    position[j] = p < 0 ? glm::dvec3(root) : position[static_cast<size_t>(p)] + world[static_cast<size_t>(p)] * glm::dvec3(s[j].offset);
  }
  for (glm::dvec3& x : position) x = to_mvn * x;
  return position;
}

TEST(Xsens, UnityPosesPlaceTheBodyWhereQuaternionPosesDo) {
  emulators::XsensStreamOptions unity;
  unity.unity = true;
  Emulated mvn(XsensSkeleton(), unity);
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, mvn.Describe());
  const std::vector<Quat> rotations = SomeRotations(23);
  const Vec3 root(0.3f, -0.4f, 0.95f);
  Feed(decoder, sink, mvn.Whole(1, rotations, root));
  ASSERT_EQ(sink.poses.size(), 1u);
  const Skeleton& s = sink.skeletons.back();
  EXPECT_EQ(s.axes(), kUnityAxes);
  ASSERT_EQ(s.size(), 23u);
  // Every joint of the Unity pose on its Unity skeleton lands where the pose puts it on MVN's.
  const std::vector<glm::dvec3> want = WorldPositions(XsensSkeleton(), rotations, root);
  const std::vector<glm::dvec3> got = WorldPositions(s, sink.poses[0].rotations, sink.poses[0].root);
  for (size_t j = 0; j < 23; ++j) EXPECT_LT(glm::length(got[j] - want[j]), 1e-5) << s[j].name;
  // Quaternion poses of the same character then are a second pose type: dropped while Unity's come.
  Emulated quaternions;
  Feed(decoder, sink, quaternions.Whole(2, rotations), 50000, 1'500'000);
  EXPECT_EQ(sink.dropped(DropReason::kXsensType), 1u);
  // A second later, Unity's have stopped: the quaternion poses are taken, with MVN's axes.
  Feed(decoder, sink, quaternions.Whole(3, rotations), 50000, 1'100'000'000);
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_EQ(sink.skeletons.back(), XsensSkeleton());
  EXPECT_NE(sink.poses[1].session, sink.poses[0].session);
}

TEST(Xsens, FingersAreJointsAndPropsAreSkipped) {
  Emulated gloved(XsensSkeletonWithFingers());
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, gloved.Describe());
  EXPECT_EQ(sink.skeletons.back(), XsensSkeletonWithFingers());
  const std::vector<Quat> rotations = SomeRotations(63);
  Bytes pose = gloved.Whole(1, rotations);
  ASSERT_EQ(pose[11], 63);
  ASSERT_EQ(pose[19], 40);
  Feed(decoder, sink, pose);
  ASSERT_EQ(sink.poses.size(), 1u);
  ASSERT_EQ(sink.poses[0].rotations.size(), 63u);
  for (size_t j = 0; j < 63; ++j) EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[j], rotations[j], 4e-6)) << j;
  // Two props after the body, the fingers renumbered after them, as MVN lays them out.
  Bytes with_props(pose.begin(), pose.begin() + 24 + 23 * 32);
  Writer props;
  props.Item(24, Vec3(1.5f, -2.5f, 0.75f), std::sqrt(0.5f), std::sqrt(0.5f), 0, 0);
  props.Item(25, Vec3(1.5f, -2.5f, 0.75f), std::numeric_limits<float>::quiet_NaN(), 0, 0, 0);  // not read
  with_props.insert(with_props.end(), props.b.begin(), props.b.end());
  for (size_t i = 23; i < 63; ++i) {
    Bytes item(pose.begin() + static_cast<long>(24 + i * 32), pose.begin() + static_cast<long>(24 + (i + 1) * 32));
    item[3] = static_cast<uint8_t>(item[3] + 2);
    with_props.insert(with_props.end(), item.begin(), item.end());
  }
  with_props[11] = 65;
  with_props[18] = 2;
  with_props[6 + 3] = 2;  // the next sample
  const uint16_t size = static_cast<uint16_t>(with_props.size() - 24);
  with_props[22] = static_cast<uint8_t>(size >> 8), with_props[23] = static_cast<uint8_t>(size);
  Feed(decoder, sink, with_props);
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_EQ(sink.poses[1].rotations, sink.poses[0].rotations);
  EXPECT_EQ(sink.total_drops(), 0u);
  // Gloves taken off: 23 segments, another skeleton, re-announced, a new session.
  Emulated bare;
  const size_t announced = sink.announcements.size();
  Feed(decoder, sink, bare.Whole(3, SomeRotations(23)));
  ASSERT_EQ(sink.announcements.size(), announced + 1);
  const Skeleton& body = sink.skeletons.back();
  ASSERT_EQ(body.size(), 23u);
  for (size_t j = 0; j < 23; ++j) EXPECT_EQ(body[j].offset, XsensSkeleton()[j].offset);
  EXPECT_NE(sink.poses.back().session, sink.poses[1].session);
}

TEST(Xsens, TheListenerTakesItsSettings) {
  const ListenerKind& kind = *FindListenerKind("xsens").value();
  EXPECT_EQ(kind.default_port, 9763);
  EXPECT_EQ(kind.flag, "xsens-in");
  const auto make = [&](std::vector<std::pair<std::string, std::string>> options) {
    ListenerSettings settings;
    settings.options = std::move(options);
    return kind.make(settings);
  };
  EXPECT_TRUE(make({}).ok());
  EXPECT_TRUE(make({{"character", "7"}, {"unit", "cm"}}).ok());
  EXPECT_TRUE(make({{"unit", "auto"}}).ok());
  for (const char* bad : {"256", "-1", "x", "", "1.5", "+3"}) {
    Result<std::unique_ptr<IngressDecoder>> made = make({{"character", bad}});
    ASSERT_FALSE(made.ok()) << bad;
    EXPECT_NE(made.message().find("character must be a whole number from 0 to 255"), std::string::npos) << made.message();
  }
  Result<std::unique_ptr<IngressDecoder>> unit = make({{"unit", "inch"}});
  ASSERT_FALSE(unit.ok());
  EXPECT_NE(unit.message().find("unit must be m, cm or auto, not 'inch'"), std::string::npos);
  // `character 1`: only character 1's datagrams; `unit cm`: its positions are centimetres.
  Result<std::unique_ptr<IngressDecoder>> made = make({{"character", "1"}, {"unit", "cm"}});
  ASSERT_TRUE(made.ok());
  IngressDecoder& decoder = **made;
  RecordingSink sink;
  Emulated zero(XsensSkeleton(), {}, 0), one(XsensSkeleton(), {}, 1);
  for (Emulated* e : {&zero, &one}) {
    for (Bytes b : e->Describe()) {
      Datagram d{b, net::Endpoint::LoopbackV4(50000), 1, false, 0};
      decoder.Decode(d, sink);
    }
  }
  EXPECT_EQ(sink.dropped(DropReason::kXsensCharacter), 3u);
  ASSERT_FALSE(sink.skeletons.empty());
  EXPECT_EQ(sink.skeletons.back().axes().units_per_meter, 100.0);
  for (const auto& a : sink.announcements) EXPECT_EQ(a.stream, "xsens:Performer");
}

TEST(Xsens, TheEmulatorTakesOnlyMvnsSkeleton) {
  EXPECT_TRUE(emulators::MakeXsens(XsensSkeleton(), {}).ok());
  EXPECT_TRUE(emulators::MakeXsens(XsensSkeletonWithFingers(), {}).ok());
  SkeletonBuilder other("other");
  other.Add("Hips", "", Vec3(0.0f));
  EXPECT_FALSE(emulators::MakeXsens(other.Build().value(), {}).ok());
  emulators::Actor big;
  big.id = 256;
  EXPECT_FALSE(emulators::MakeXsens(XsensSkeleton(), big).ok());
  emulators::XsensStreamOptions unity;
  unity.unity = true;
  EXPECT_FALSE(emulators::MakeXsensWith(XsensSkeletonWithFingers(), {}, unity).ok());
}

}  // namespace
}  // namespace animera
