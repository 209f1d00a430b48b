// SPDX-License-Identifier: MIT
//
// VMC out without sockets (vmc_harness.h): the encoder's bundles, each axis convention in Unity space, and
// world-space agreement with a real capture. (vmc_decoder_test.cc reads VMC in, vmc_engine_test.cc runs
// both through the engine, and tests/vmc_e2e_test.cc checks the same over real sockets against liblo.)
#include <algorithm>
#include <cstring>
#include <map>

#include "kernel/retarget_job.h"
#include "oracle.h"
#include "protocols/vmc/encoder.h"
#include "protocols/vmc/humanoid.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "protocols/registry/output_formats.h"
#include "test_support.h"
#include "vmc_harness.h"

namespace animera {
namespace {

using namespace vmc_harness;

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

}  // namespace
}  // namespace animera
