// SPDX-License-Identifier: MIT
//
// VMC out and in without sockets: the encoder's bundles, the decoder's skeletons and frames, world-space
// agreement with a real capture in Unity space, the round trip VMC out -> VMC in, and malformed input
// counted while a live stream keeps flowing. (tests/vmc_e2e_test.cc checks the same over real sockets
// against liblo.)
#include <algorithm>
#include <cstring>
#include <deque>
#include <map>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "engine/engine.h"
#include "io/formats.h"
#include "kernel/retarget_job.h"
#include "native_client.h"
#include "oracle.h"
#include "protocols/native/decoder.h"
#include "protocols/native/messages.h"
#include "protocols/osc/osc.h"
#include "protocols/vmc/decoder.h"
#include "protocols/vmc/encoder.h"
#include "protocols/vmc/humanoid.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "server/config.h"
#include "collecting_transmitter.h"
#include "recording_sink.h"
#include "test_support.h"
#include "protocols/registry/output_formats.h"

namespace animera {
namespace {

CharacterFile Load(const std::string& name) { return std::move(LoadCharacter(name).value()); }

// One frame as a receiver reads it, through our OSC reader.
struct Bone {
  std::string name;
  Vec3 position{0.0f};
  Quat rotation;
};
struct VmcFrame {
  std::vector<std::string> addresses;  // every message, in order
  std::vector<size_t> sizes;           // every datagram's
  std::vector<Bone> bones;
  Vec3 root_position{0.0f};
  Quat root_rotation;
  size_t applies = 0;
  bool all_bundles = true;
};

VmcFrame Read(std::span<const std::span<const uint8_t>> datagrams) {
  VmcFrame f;
  for (std::span<const uint8_t> d : datagrams) {
    f.sizes.push_back(d.size());
    f.all_bundles = f.all_bundles && d.size() >= 8 && std::memcmp(d.data(), "#bundle", 8) == 0;
    const osc::ReadStatus status = osc::Read(d, [&](const osc::Message& m, osc::Arguments a) {
      f.addresses.emplace_back(m.address);
      if (m.address == "/VMC/Ext/Blend/Apply") ++f.applies;
      if (m.address != "/VMC/Ext/Bone/Pos" && m.address != "/VMC/Ext/Root/Pos") return;
      std::string_view name;
      float v[7];
      EXPECT_TRUE(a.NextString(name));
      for (float& x : v) EXPECT_TRUE(a.NextFloat(x));
      if (m.address == "/VMC/Ext/Root/Pos") {
        f.root_position = Vec3(v[0], v[1], v[2]);
        f.root_rotation = Quat{v[3], v[4], v[5], v[6]};
      } else {
        f.bones.push_back({std::string(name), Vec3(v[0], v[1], v[2]), Quat{v[3], v[4], v[5], v[6]}});
      }
    });
    EXPECT_TRUE(status.ok()) << osc::ReadResultDescription(status.result);
  }
  return f;
}

// A retarget and its VMC encoder, run on source frames.
struct VmcOut {
  VmcOut(const Skeleton& source, const Skeleton& target, RetargetOptions options = {})
      : retarget(BuildRetarget(source, target, AutoJointMap(source, target), options).value()) {
    encoder = std::move(vmc::MakeEncoder(EncoderSetup{"s", &target, &retarget.table, 1, 1, 0}).value());
  }
  VmcFrame Encode(std::span<const Quat> pose, Vec3 root) {
    Vec3 out(0.0f);
    EXPECT_TRUE((RetargetJob{&retarget.table, pose, root, encoder->Rotations(0), retarget.table.root.target_joint >= 0 ? &out : nullptr}.Run()));
    encoder->Encode(0, FrameStamps{1, 1, 0, 0, 2'500'000'000}, out);
    return Read(encoder->Datagrams(0));
  }
  Retarget retarget;
  std::unique_ptr<EgressEncoder> encoder;
};

TEST(VmcEncoder, FrameIsBundlesOfAtMost1200BytesEndingInOneApply) {
  const CharacterFile cmu = Load(test::Capture("01_01.bvh"));
  const CharacterFile unity = Load("unity");
  VmcOut out(cmu.skeleton, unity.skeleton);
  const VmcFrame f = out.Encode(cmu.motion->Frame(100), cmu.motion->root_positions[100]);
  EXPECT_TRUE(f.all_bundles);
  EXPECT_EQ(f.sizes.size(), 4u) << "55 bones take four bundles";
  for (size_t s : f.sizes) EXPECT_LE(s, vmc::kMaxBundleBytes);
  ASSERT_GE(f.addresses.size(), 59u);
  EXPECT_EQ(f.addresses.front(), "/VMC/Ext/Root/Pos");
  const std::vector<std::string> tail(f.addresses.end() - 3, f.addresses.end());
  EXPECT_EQ(tail, (std::vector<std::string>{"/VMC/Ext/OK", "/VMC/Ext/T", "/VMC/Ext/Blend/Apply"}));
  EXPECT_EQ(f.applies, 1u);
  // Every joint, in the character's order, and nothing else.
  ASSERT_EQ(f.bones.size(), unity.skeleton.size());
  for (size_t j = 0; j < f.bones.size(); ++j) EXPECT_EQ(f.bones[j].name, unity.skeleton[j].name);
}

TEST(VmcEncoder, BonesCarryRestOffsetsAndTheHipsCarryRootMotion) {
  const CharacterFile cmu = Load(test::Capture("01_01.bvh"));
  const CharacterFile unity = Load("unity");
  VmcOut out(cmu.skeleton, unity.skeleton);
  for (size_t frame : {0u, 500u}) {
    const VmcFrame f = out.Encode(cmu.motion->Frame(frame), cmu.motion->root_positions[frame]);
    // Root motion: the source hips scaled by the ratio of hip heights, in metres.
    const Vec3 want = static_cast<float>(out.retarget.root_scale) * cmu.motion->root_positions[frame];
    EXPECT_NEAR(f.bones[0].position.x, -want.x, 1e-5) << "BVH's right-handed x is Unity's -x";
    EXPECT_NEAR(f.bones[0].position.y, want.y, 1e-5);
    EXPECT_NEAR(f.bones[0].position.z, want.z, 1e-5);
    for (size_t j = 1; j < f.bones.size(); ++j) EXPECT_EQ(f.bones[j].position, unity.skeleton[j].offset) << f.bones[j].name;
    EXPECT_EQ(f.root_position, Vec3(0.0f));
    EXPECT_EQ(f.root_rotation, kIdentityQuat);
  }
  // Frame 0 of 01_01 has the hips 17.87 units up; the scale puts them near the character's 0.96 m.
  EXPECT_NEAR(out.Encode(cmu.motion->Frame(0), cmu.motion->root_positions[0]).bones[0].position.y, 0.96, 0.05);
}

TEST(VmcEncoder, ConvertsACharacterInItsOwnAxesToUnitySpace) {
  // A right-handed Y-up character in centimetres: a 90 degree left turn about Y is a -90 degree turn in
  // Unity's left-handed frame (docs/math.md), and 10 cm along +x is 0.1 m along -x.
  SkeletonBuilder b("rh");
  b.SetAxes(kBvhAxes);
  b.Add("root", "", Vec3(0, 100, 0));
  b.Add("arm", "root", Vec3(10, 0, 0));
  const Skeleton character = b.Build().value();
  VmcOut out(character, character, [] {
    RetargetOptions o;
    o.align_rest_pose = false;
    return o;
  }());
  const Quat turn = FromGlm(glm::angleAxis(glm::radians(90.0), glm::dvec3(0, 1, 0)));
  const std::vector<Quat> pose = {turn, kIdentityQuat};
  const VmcFrame f = out.Encode(pose, Vec3(0, 100, 0));
  ASSERT_EQ(f.bones.size(), 2u);
  EXPECT_TRUE(test::RotationNear(f.bones[0].rotation, FromGlm(glm::angleAxis(glm::radians(-90.0), glm::dvec3(0, 1, 0))), 1e-6));
  EXPECT_NEAR(f.bones[1].position.x, -0.1f, 1e-7);
  EXPECT_NEAR(f.bones[0].position.y, 1.0f, 1e-6);
}

// The conversions docs/vmc.md tabulates, one character per convention: the rotation and the offset a
// joint has in its own axes, and what arrives in Unity space.
TEST(VmcEncoder, ConvertsEachConventionAsDocumented) {
  struct Row {
    const char* axes;
    Quat (*rotation)(Quat);
    Vec3 (*position)(Vec3);
  };
  const Row rows[] = {
      {"unity", [](Quat q) { return q; }, [](Vec3 p) { return p; }},
      {"bvh", [](Quat q) { return Quat{q.x, -q.y, -q.z, q.w}; }, [](Vec3 p) { return 0.01f * Vec3(-p.x, p.y, p.z); }},
      {"unreal", [](Quat q) { return Quat{q.y, q.z, q.x, q.w}; }, [](Vec3 p) { return 0.01f * Vec3(p.y, p.z, p.x); }},
      {"up=z,forward=y,hand=left,unit=cm", [](Quat q) { return Quat{-q.x, q.z, q.y, q.w}; },
       [](Vec3 p) { return 0.01f * Vec3(-p.x, p.z, p.y); }},
  };
  const Quat q = FromGlm(glm::normalize(glm::dquat(0.8, 0.1, 0.3, 0.5)));
  const Vec3 offset(1, 2, 3);
  RetargetOptions off;
  off.align_rest_pose = false;
  for (const Row& row : rows) {
    SkeletonBuilder b(row.axes);
    b.SetAxes(ParseAxisConvention(row.axes).value());
    b.Add("root", "", Vec3(0));
    b.Add("arm", "root", offset);
    const Skeleton character = b.Build().value();
    VmcOut out(character, character, off);
    const VmcFrame f = out.Encode(std::vector<Quat>{kIdentityQuat, q}, Vec3(0));
    ASSERT_EQ(f.bones.size(), 2u);
    const Quat want = row.rotation(q);
    EXPECT_NEAR(f.bones[1].rotation.x, want.x, 1e-6) << row.axes;
    EXPECT_NEAR(f.bones[1].rotation.y, want.y, 1e-6) << row.axes;
    EXPECT_NEAR(f.bones[1].rotation.z, want.z, 1e-6) << row.axes;
    EXPECT_NEAR(f.bones[1].rotation.w, want.w, 1e-6) << row.axes;
    const Vec3 p = row.position(offset);
    EXPECT_NEAR(glm::length(f.bones[1].position - p), 0.0f, 1e-6) << row.axes;
  }
}

// World positions in Unity space from a VMC frame: identity rests, the sent offsets, Unity's hierarchy.
std::map<std::string, glm::dvec3> UnityWorld(const VmcFrame& f) {
  const Skeleton& h = vmc::Humanoid();
  std::map<std::string, glm::dvec3> position;
  std::map<std::string, glm::dquat> rotation;
  for (const Bone& b : f.bones) {
    const int j = h.Find(b.name);
    EXPECT_GE(j, 0) << b.name;
    if (j < 0) continue;
    const std::string parent = h[j].parent == kNoParent ? "" : h[h[j].parent].name;
    const glm::dquat pr = parent.empty() ? glm::dquat(1, 0, 0, 0) : rotation.at(parent);
    const glm::dvec3 pp = parent.empty() ? glm::dvec3(0) : position.at(parent);
    position[b.name] = pp + pr * glm::dvec3(b.position);
    rotation[b.name] = pr * ToGlmD(b.rotation);
  }
  return position;
}

std::string Sci(double x) {
  char s[32];
  std::snprintf(s, sizeof s, "%.3g", x);
  return s;
}

double Angle(glm::dvec3 a, glm::dvec3 b) {
  return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

TEST(Vmc, BoneDirectionsInUnitySpaceEqualTheCaptures) {
  const CharacterFile cmu = Load(test::Capture("01_01.bvh"));
  const CharacterFile unity = Load("unity");
  VmcOut out(cmu.skeleton, unity.skeleton);
  const JointMap map = AutoJointMap(cmu.skeleton, unity.skeleton);
  const glm::dmat3 to_unity = ConversionMatrix(cmu.skeleton.axes(), kUnityAxes);
  // Every mapped bone with one child, both ends mapped to a source bone and its child: alignment makes
  // it point along that source bone. (Where the source has a joint between them, as CMU's Neck1 between
  // Neck and Head, the chain folds that joint into the child, and the bones differ by its bend.)
  std::vector<std::pair<int, int>> bones;
  for (size_t j = 0; j < unity.skeleton.size(); ++j) {
    std::vector<int> children;
    for (size_t c = 0; c < unity.skeleton.size(); ++c) {
      if (unity.skeleton[c].parent == static_cast<int>(j)) children.push_back(static_cast<int>(c));
    }
    if (children.size() == 1 && map.source_of_target[j] >= 0 && map.source_of_target[children[0]] >= 0 &&
        cmu.skeleton[map.source_of_target[children[0]]].parent == map.source_of_target[j]) {
      bones.emplace_back(static_cast<int>(j), children[0]);
    }
  }
  ASSERT_GE(bones.size(), 12u) << "arms, legs, feet, neck";
  double worst = 0;
  for (size_t frame = 0; frame < cmu.motion->frame_count(); frame += 7) {
    const VmcFrame f = out.Encode(cmu.motion->Frame(frame), cmu.motion->root_positions[frame]);
    const std::map<std::string, glm::dvec3> t = UnityWorld(f);
    const std::vector<glm::dvec3> s = test::WorldPositions(cmu.skeleton, test::ToDouble(cmu.motion->Frame(frame)), glm::dvec3(0));
    for (const auto& [j, c] : bones) {
      const glm::dvec3 target = t.at(unity.skeleton[c].name) - t.at(unity.skeleton[j].name);
      const glm::dvec3 source = to_unity * (s[map.source_of_target[c]] - s[map.source_of_target[j]]);
      worst = std::max(worst, Angle(target, source));
    }
  }
  EXPECT_LT(worst, 1e-4) << "radians";
  RecordProperty("worst_radians", Sci(worst));
}

// --- VMC in -------------------------------------------------------------------------------------------

using Sink = test::RecordingSink;

void Feed(vmc::Decoder& decoder, Sink& sink, std::span<const uint8_t> bytes, uint16_t port = 39000) {
  std::vector<uint8_t> copy(bytes.begin(), bytes.end());
  Datagram d{copy, net::Endpoint::LoopbackV4(port), 1'000'000, false, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}

// A datagram of one bundle built by hand: each message (address, bone name, 7 floats) or a bare address.
struct Message {
  std::string address, name;
  std::vector<float> values;
};
std::vector<uint8_t> Bundle(const std::vector<Message>& messages) {
  std::vector<uint8_t> buffer(8192);
  osc::Writer w(buffer);
  w.BeginBundle();
  for (const Message& m : messages) {
    const std::string tags = (m.name.empty() ? "" : "s") + std::string(m.values.size(), 'f');
    w.BeginMessage(m.address, tags);
    if (!m.name.empty()) w.AddString(m.name);
    for (float v : m.values) w.AddFloat(v);
    w.EndMessage();
  }
  w.EndBundle();
  EXPECT_FALSE(w.overflowed());
  return {w.bytes().begin(), w.bytes().end()};
}
Message BonePos(const std::string& name, Vec3 p, Quat q = kIdentityQuat) {
  return {"/VMC/Ext/Bone/Pos", name, {p.x, p.y, p.z, q.x, q.y, q.z, q.w}};
}
const Message kApply{"/VMC/Ext/Blend/Apply", "", {}};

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

// --- Through the engine -------------------------------------------------------------------------------

struct Harness {
  std::deque<std::unique_ptr<engine::RetargetBuild>> builds;
  engine::Engine engine;
  std::vector<std::vector<uint8_t>> sent;
  std::vector<net::Endpoint> sent_to;
  test::CollectingTransmitter shell;
  engine::Outbox out;

  explicit Harness(engine::EngineConfig config)
      : engine(std::move(config), [this](std::unique_ptr<engine::RetargetBuild> b) { builds.push_back(std::move(b)); }, 1),
        out(shell, engine::OutboxCapacity(engine.config())) {
    shell.now = 2;
    shell.seen = [this](const engine::Outbound& o) {
      sent.emplace_back(o.bytes.begin(), o.bytes.end());
      sent_to.push_back(*o.to);
    };
  }
  void Run(IngressDecoder& decoder, std::vector<std::vector<uint8_t>> datagrams, uint16_t port = 40000) {
    const size_t before = sent.size();
    std::vector<Datagram> batch;
    for (auto& d : datagrams) batch.push_back({d, net::Endpoint::LoopbackV4(port), 2, false, 0});
    engine.OnDatagrams(batch, decoder, 2, out);
    // Control requests, as a client sends them: a Challenge is answered with the request again.
    std::optional<std::vector<uint8_t>> token;
    for (size_t i = before; i < sent.size(); ++i) {
      if (!token) token = test::ChallengeTokenOf(sent[i]);
    }
    if (token && decoder.serves_subscribers()) {
      sent.resize(before);
      sent_to.resize(before);
      for (auto& d : datagrams) d = test::WithToken(d, *token);
      return Run(decoder, std::move(datagrams), port);
    }
    while (!builds.empty()) {
      builds.front()->Run();
      engine.CompleteBuild(std::move(builds.front()), out);
      builds.pop_front();
    }
  }
  std::vector<std::vector<uint8_t>> TakeSent() {
    sent_to.clear();
    return std::exchange(sent, {});
  }
  uint64_t dropped(DropReason r) const { return engine.stats().drops[static_cast<size_t>(r)]; }
};

std::vector<uint8_t> Bytes(const flatbuffers::FlatBufferBuilder& b) { return {b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()}; }

std::vector<uint8_t> SourceFrame(const std::string& stream, uint64_t sequence, std::span<const Quat> pose, Vec3 root) {
  flatbuffers::FlatBufferBuilder b;
  native::BuildSourceFrame(b, {stream, sequence, 9, 0, 0, root}, pose);
  return Bytes(b);
}

std::vector<uint8_t> Subscription(const std::string& stream, const std::string& character, bool align = true) {
  SubscriptionRequest r;
  r.stream = stream;
  r.character = character;
  r.retarget.align_rest_pose = align;
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, r);
  return Bytes(b);
}

std::vector<std::vector<Quat>> TargetFrames(const std::vector<std::vector<uint8_t>>& sent) {
  std::vector<std::vector<Quat>> frames;
  for (const auto& d : sent) {
    if (native::Inspect(d).kind != native::MessageKind::kTargetFrame) continue;
    const std::span<const Quat> r = native::Rotations(*fb::GetTargetFrame(d.data()));
    frames.emplace_back(r.begin(), r.end());
  }
  return frames;
}

// CMU -> VMC out (the unity character) -> VMC in -> HumanIK equals CMU -> HumanIK directly, within
// float32 on the wire, with rest-pose alignment off (both paths hand every mapped joint its source's
// world rotation delta) and on (the intermediate humanoid's aligned rest is what VMC in reads back).
TEST(Vmc, RoundTripThroughVmcEqualsTheDirectRetarget) {
  const CharacterFile cmu = Load(test::Capture("01_01.bvh"));
  const CharacterFile humanik = Load("humanik");
  for (bool align : {false, true}) {
    server::ServerConfig performer_config = server::DefaultServerConfig();
    performer_config.stream_skeletons["mocap"] = "cmu";
    performer_config.characters["cmu"] = std::make_shared<const Skeleton>(cmu.skeleton);
    engine::Destination to_vmc;
    to_vmc.address = net::Endpoint::LoopbackV4(39539);
    to_vmc.stream = "mocap";
    to_vmc.character = "unity";
    to_vmc.retarget.align_rest_pose = align;
    to_vmc.format = FindOutputFormat("vmc").value();
    performer_config.destinations.push_back(to_vmc);
    Harness performer(std::move(performer_config));
    native::Decoder ingress(native::Port::kIngress);
    performer.Run(ingress, {});  // the destination's build

    Harness marionette(server::DefaultServerConfig());
    vmc::Decoder vmc_in({"performer", nullptr});
    native::Decoder control(native::Port::kSubscribers, &DefaultOutputFormat());
    RetargetOptions options;
    options.align_rest_pose = align;
    double worst_local = 0, worst_direction = 0;
    size_t compared = 0;
    std::optional<Retarget> direct;
    std::optional<JointMap> map;
    for (size_t frame = 0; frame < cmu.motion->frame_count(); frame += 11) {
      performer.Run(ingress, {SourceFrame("mocap", frame + 1, cmu.motion->Frame(frame), cmu.motion->root_positions[frame])});
      std::vector<std::vector<uint8_t>> vmc = performer.TakeSent();
      ASSERT_EQ(vmc.size(), 4u) << "one frame of bundles";
      marionette.Run(vmc_in, vmc, 50000);
      if (frame == 0) {
        // The VMC stream is known now; subscribe a HumanIK character to it, then send the frame again.
        marionette.Run(control, {Subscription("performer", "humanik", align)}, 50001);
        marionette.TakeSent();
        marionette.Run(vmc_in, vmc, 50000);
      }
      const std::vector<std::vector<Quat>> got = TargetFrames(marionette.TakeSent());
      ASSERT_EQ(got.size(), 1u) << "frame " << frame;
      if (!direct) {
        map = AutoJointMap(cmu.skeleton, humanik.skeleton);
        direct = BuildRetarget(cmu.skeleton, humanik.skeleton, *map, options).value();
      }
      std::vector<Quat> want(humanik.skeleton.size());
      ASSERT_TRUE((RetargetJob{&direct->table, cmu.motion->Frame(frame), Vec3(0), want, nullptr}.Run()));
      const std::vector<glm::dvec3> gp = test::WorldPositions(humanik.skeleton, test::ToDouble(got[0]), glm::dvec3(0));
      const std::vector<glm::dvec3> wp = test::WorldPositions(humanik.skeleton, test::ToDouble(want), glm::dvec3(0));
      for (size_t j = 0; j < want.size(); ++j) {
        worst_local = std::max(worst_local, AngleBetween(got[0][j], want[j]));
        const int parent = humanik.skeleton[j].parent;
        if (parent != kNoParent && map->source_of_target[j] >= 0 && map->source_of_target[parent] >= 0) {
          worst_direction = std::max(worst_direction, Angle(gp[j] - gp[parent], wp[j] - wp[parent]));
        }
      }
      ++compared;
    }
    EXPECT_GT(compared, 200u);
    EXPECT_LT(worst_local, 1e-4) << "radians, local rotations, alignment " << align;
    EXPECT_LT(worst_direction, 1e-4) << "radians, bone directions, alignment " << align;
    RecordProperty(std::string("worst_local_radians_align_") + (align ? "on" : "off"), Sci(worst_local));
    RecordProperty(std::string("worst_direction_radians_align_") + (align ? "on" : "off"), Sci(worst_direction));
  }
}

// Malformed OSC of every kind, and VMC messages that are not right, each counted under its reason while
// a live VMC stream keeps reaching its subscriber.
TEST(Vmc, MalformedInputIsCountedWhileTheStreamKeepsFlowing) {
  Harness h(server::DefaultServerConfig());
  vmc::Decoder vmc_in({"performer", nullptr});
  native::Decoder control(native::Port::kSubscribers, &DefaultOutputFormat());
  const auto frame = [](float y) { return Bundle({BonePos("Hips", Vec3(0, y, 0)), BonePos("Spine", Vec3(0, 0.1f, 0)), kApply}); };
  h.Run(vmc_in, {frame(1.0f)});
  h.Run(control, {Subscription("performer", "humanik")}, 50001);
  h.TakeSent();

  const std::vector<uint8_t> good = frame(1.0f);
  const auto with = [&](size_t at, std::initializer_list<uint8_t> bytes) {
    std::vector<uint8_t> d = good;
    std::copy(bytes.begin(), bytes.end(), d.begin() + static_cast<std::ptrdiff_t>(at));
    return d;
  };
  const auto message = [](const std::string& address, const std::string& tags, auto&& add) {
    std::vector<uint8_t> buffer(512);
    osc::Writer w(buffer);
    w.BeginMessage(address, tags);
    add(w);
    w.EndMessage();
    return std::vector<uint8_t>(w.bytes().begin(), w.bytes().end());
  };
  // Bytes 16..19 are the first element's size; the message then starts with "/VMC/Ext/Bone/Pos\0\0\0"
  // and ",sfffffff\0\0\0".
  const size_t first = 20, tags = first + 20;
  struct Case {
    std::string what;
    std::vector<uint8_t> bytes;
    DropReason reason;
  };
  std::vector<uint8_t> deep;
  for (int i = 0; i < 9; ++i) {  // nine bundles, each holding the next: one past the depth limit
    std::vector<uint8_t> outer = {'#', 'b', 'u', 'n', 'd', 'l', 'e', 0, 0, 0, 0, 0, 0, 0, 0, 1};
    if (!deep.empty()) {
      const uint32_t size = static_cast<uint32_t>(deep.size());
      outer.insert(outer.end(), {static_cast<uint8_t>(size >> 24), static_cast<uint8_t>(size >> 16), static_cast<uint8_t>(size >> 8),
                                 static_cast<uint8_t>(size)});
      outer.insert(outer.end(), deep.begin(), deep.end());
    }
    deep = std::move(outer);
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Case> cases = {
      {"truncated string", [&] {
         std::vector<uint8_t> d = message("/VMC/Ext/Bone/Pos", "s", [](osc::Writer& w) { w.AddString("LeftUpperArm"); });
         d.resize(d.size() - 8);  // inside the bone's name
         return d;
       }(), DropReason::kOscTruncated},
      {"bundle element size that lies", with(16, {0, 0, 0x40, 0}), DropReason::kOscElementSize},
      {"element size not a multiple of 4", with(16, {0, 0, 0, 0x53}), DropReason::kOscElementSize},
      {"non-zero padding", with(first + 18, {'x'}), DropReason::kOscPadding},
      {"type tags without ','", with(tags, {'x'}), DropReason::kOscTypeTags},
      {"unknown type tag", with(tags + 1, {'Q'}), DropReason::kOscTypeTags},
      {"bundles nested too deep", deep, DropReason::kOscTooDeep},
      {"not OSC", {'A', 'M', 'S', 'F', 1, 2, 3, 4}, DropReason::kOscNotOsc},
      {"bytes after the last argument", [&] {
         std::vector<uint8_t> d = message("/VMC/Ext/T", "f", [](osc::Writer& w) { w.AddFloat(1); });
         d.insert(d.end(), {0, 0, 0, 0});
         return d;
       }(), DropReason::kOscTrailing},
      {"NaN in a bone", Bundle({BonePos("Spine", Vec3(nan, 0, 0))}), DropReason::kNonFinite},
      {"rotation far from unit", Bundle({{"/VMC/Ext/Bone/Pos", "Spine", {0, 0, 0, 0, 0, 0, 2}}}), DropReason::kNotNormalized},
      {"too few arguments", Bundle({{"/VMC/Ext/Bone/Pos", "Spine", {0, 0, 0}}}), DropReason::kVmcArguments},
      {"wrong argument types", message("/VMC/Ext/Bone/Pos", "ifffffff",
                                       [](osc::Writer& w) {
                                         w.AddInt(1);
                                         for (int i = 0; i < 7; ++i) w.AddFloat(0);
                                       }),
       DropReason::kVmcArguments},
      {"extra arguments", Bundle({{"/VMC/Ext/Bone/Pos", "Spine", {0, 0.1f, 0, 0, 0, 0, 1, 5}}}), DropReason::kVmcExtraArguments},
      {"unknown address", Bundle({{"/avatar/parameters/x", "", {1}}}), DropReason::kVmcAddress},
      {"unknown bone", Bundle({BonePos("Tail", Vec3(0))}), DropReason::kVmcBone},
  };
  ASSERT_GE(cases.size(), 10u);
  float y = 1.0f;
  for (const Case& c : cases) {
    const DropCounts before = h.engine.stats().drops;
    y += 0.01f;
    h.Run(vmc_in, {c.bytes, frame(y)}, 40000);
    EXPECT_EQ(h.dropped(c.reason), before[static_cast<size_t>(c.reason)] + 1) << c.what;
    EXPECT_EQ(TargetFrames(h.TakeSent()).size(), 1u) << "the live frame after " << c.what;
  }
}

// The sequences of the TargetFrames among `sent`, in order.
std::vector<uint64_t> SequencesSent(const std::vector<std::vector<uint8_t>>& sent) {
  std::vector<uint64_t> sequences;
  for (const auto& d : sent) {
    if (native::Inspect(d).kind == native::MessageKind::kTargetFrame) sequences.push_back(fb::GetTargetFrame(d.data())->sequence());
  }
  return sequences;
}

// A frame that lacks a bone is complete only when the next frame begins, in the next frame's datagram
// and so in its receive batch: it still goes out, one frame late, instead of being superseded.
TEST(Vmc, AFrameLackingABoneGoesOutOneFrameLateNotSuperseded) {
  Harness h(server::DefaultServerConfig());
  vmc::Decoder vmc_in({"performer", nullptr});
  native::Decoder control(native::Port::kSubscribers, &DefaultOutputFormat());
  const auto whole = [](float y) { return Bundle({BonePos("Hips", Vec3(0, y, 0)), BonePos("Spine", Vec3(0, 0.1f, 0)), kApply}); };
  const auto lacking = [](float y) { return Bundle({BonePos("Hips", Vec3(0, y, 0)), kApply}); };
  h.Run(vmc_in, {whole(1.0f)});
  h.Run(control, {Subscription("performer", "humanik")}, 50001);
  h.TakeSent();
  h.Run(vmc_in, {whole(1.1f)});
  EXPECT_EQ(SequencesSent(h.TakeSent()), (std::vector<uint64_t>{2}));
  h.Run(vmc_in, {lacking(1.2f)});
  EXPECT_TRUE(SequencesSent(h.TakeSent()).empty()) << "it waits for the next frame to begin";
  h.Run(vmc_in, {whole(1.3f)});
  EXPECT_EQ(SequencesSent(h.TakeSent()), (std::vector<uint64_t>{3, 4})) << "the late frame, then the next";
  // Both in one receive batch, too.
  h.Run(vmc_in, {lacking(1.4f), whole(1.5f)});
  EXPECT_EQ(SequencesSent(h.TakeSent()), (std::vector<uint64_t>{5, 6}));
  EXPECT_EQ(h.dropped(DropReason::kSupersededInBatch), 0u);
  // Two whole frames in one batch are still one frame out: the newest.
  h.Run(vmc_in, {whole(1.6f), whole(1.7f)});
  EXPECT_EQ(SequencesSent(h.TakeSent()), (std::vector<uint64_t>{8}));
  EXPECT_EQ(h.dropped(DropReason::kSupersededInBatch), 1u);
}

// A subscriber waiting for a VMC stream: the stream's first frame announces it and starts the
// retarget's build, so no output can send that frame. It is counted (`building`), so every frame in is
// sent or counted under a reason.
TEST(Vmc, AStreamsFirstFrameWhileItsRetargetBuildsIsCounted) {
  Harness h(server::DefaultServerConfig());
  vmc::Decoder vmc_in({"performer", nullptr});
  native::Decoder control(native::Port::kSubscribers, &DefaultOutputFormat());
  h.Run(control, {Subscription("performer", "humanik")}, 50001);
  h.TakeSent();
  const auto whole = [](float y) { return Bundle({BonePos("Hips", Vec3(0, y, 0)), BonePos("Spine", Vec3(0, 0.1f, 0)), kApply}); };
  h.Run(vmc_in, {whole(1.0f)});
  EXPECT_TRUE(SequencesSent(h.TakeSent()).empty());
  EXPECT_EQ(h.dropped(DropReason::kRetargetBuilding), 1u);
  h.Run(vmc_in, {whole(1.1f)});
  EXPECT_EQ(SequencesSent(h.TakeSent()), (std::vector<uint64_t>{2}));
  EXPECT_EQ(h.engine.stats().frames_in, 2u);
  EXPECT_EQ(h.dropped(DropReason::kRetargetBuilding), 1u) << "built: the next frame went out";
}

}  // namespace
}  // namespace animera
