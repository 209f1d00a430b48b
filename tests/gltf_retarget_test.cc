// SPDX-License-Identifier: MIT
//
// A real capture (CMU) onto the glTF avatar and its VRM 0.x copy, checked in world space (gltf_reader.h).
#include "gltf_reader.h"

namespace animera {
namespace {

using namespace gltf_test;

// ---------------------------------------------------------------------------------------------------
// CMU capture onto the avatar: the plain glTF (mapped as the VRM 1.0 file's roles map it, by name),
// and the VRM 0.x file, which faces the other way.

struct Target {
  std::string label;
  CharacterFile file;
  JointMap map;
};

std::vector<Target> Targets(const Skeleton& cmu) {
  std::vector<Target> targets;
  const Result<CharacterFile> vrm1 = LoadCharacter(Vrm(1), SkeletonOnly());
  const Result<CharacterFile> vrm0 = LoadCharacter(Vrm(0), SkeletonOnly());
  const Result<CharacterFile> avatar = LoadCharacter(kAvatar, SkeletonOnly());
  EXPECT_TRUE(vrm1.ok() && vrm0.ok() && avatar.ok());
  if (!vrm1.ok() || !vrm0.ok() || !avatar.ok()) return targets;
  const JointMap roles = AutoJointMap(cmu, vrm1->skeleton);
  std::string text;
  for (size_t t = 0; t < roles.source_of_target.size(); ++t) {
    if (roles.source_of_target[t] >= 0)
      text += vrm1->skeleton[t].name + " = " + cmu[static_cast<size_t>(roles.source_of_target[t])].name + "\n";
  }
  Result<JointMap> by_name = ParseJointMap(text, "map from the VRM 1.0 roles", cmu, avatar->skeleton);
  EXPECT_TRUE(by_name.ok()) << by_name.message();
  targets.push_back({"avatar.gltf", *avatar, *by_name});
  targets.push_back({"avatar_vrm0.vrm", *vrm0, AutoJointMap(cmu, vrm0->skeleton)});
  return targets;
}

// Without alignment each mapped target joint turns from its rest pose exactly as its source joint
// does, seen in the target's axes: H_j H0_j^-1 = C (G_i G0_i^-1) C^-1, C the axis conversion (a
// half turn about Y for VRM 0.x). And the whole frame equals the test oracle's retarget.
TEST(GltfRetarget, CmuToAvatarWithoutAlignmentWorldRotationsFollowTheSource) {
  const Result<CharacterFile> cmu = LoadCharacter(test::Capture("01_01.bvh"));
  ASSERT_TRUE(cmu.ok()) << cmu.message();
  const Skeleton& source = cmu->skeleton;
  const std::vector<glm::dmat3> g0 = test::WorldRotations(source, test::ToDouble(std::vector<Quat>(source.size())));
  for (const Target& target : Targets(source)) {
    const Skeleton& ts = target.file.skeleton;
    RetargetOptions options;
    options.align_rest_pose = false;
    const Result<Retarget> rig = BuildRetarget(source, ts, target.map, options);
    ASSERT_TRUE(rig.ok()) << rig.message();
    EXPECT_EQ(rig->coverage.mapped.size(), 15u) << target.label;
    const Motion out = RetargetClip(*rig, *cmu->motion);
    const glm::dmat3 c =
        ConversionMatrix(source.axes(), ts.axes()) / (ts.axes().units_per_meter / source.axes().units_per_meter);
    std::vector<glm::dquat> rest_local;
    for (const Joint& j : ts.joints()) rest_local.push_back(ToGlmD(j.rest_rotation));
    const std::vector<glm::dmat3> h0 = test::WorldRotations(ts, rest_local);
    test::OracleRig oracle{
        &source, &ts, target.map.source_of_target, rest_local, ConversionMatrix(source.axes(), ts.axes()), 1.0};
    double worst = 0, worst_oracle = 0;
    size_t compared = 0;
    for (size_t f = 0; f < out.frame_count(); f += 5) {
      const std::vector<glm::dmat3> g = test::WorldRotations(source, test::ToDouble(cmu->motion->Frame(f)));
      const std::vector<glm::dmat3> h = test::WorldRotations(ts, test::ToDouble(out.Frame(f)));
      for (size_t j = 0; j < ts.size(); ++j) {
        const int i = target.map.source_of_target[j];
        if (i < 0) continue;
        const glm::dmat3 expected =
            c * (g[static_cast<size_t>(i)] * glm::transpose(g0[static_cast<size_t>(i)])) * glm::transpose(c);
        worst = std::max(worst, AngleBetween(glm::quat_cast(h[j] * glm::transpose(h0[j])), glm::quat_cast(expected)));
        ++compared;
      }
      const std::vector<glm::dquat> expected = test::OracleRetarget(oracle, cmu->motion->Frame(f));
      for (size_t j = 0; j < ts.size(); ++j)
        worst_oracle = std::max(worst_oracle, AngleBetween(ToGlmD(out.Frame(f)[j]), expected[j]));
    }
    EXPECT_GT(compared, 1000u);
    EXPECT_LT(worst, 1e-4) << target.label << ": radians";
    EXPECT_LT(worst_oracle, 1e-4) << target.label << ": radians";
    RecordProperty("worst_world_radians_" + target.label, testing::PrintToString(worst));
  }
}

// With alignment, the avatar's limbs take the capture's rest directions, and every mapped limb bone
// then points where the capture's does, in every frame.
TEST(GltfRetarget, CmuToAvatarWithAlignmentLimbBonesAgreeWithinOneDegree) {
  const Result<CharacterFile> cmu = LoadCharacter(test::Capture("01_01.bvh"));
  ASSERT_TRUE(cmu.ok()) << cmu.message();
  const Skeleton& source = cmu->skeleton;
  const std::vector<std::pair<const char*, const char*>> bones = {
      {"CorpseToArm.L", "Arm1.L"}, {"Arm1.L", "Arm2.L"}, {"Leg1.L", "Leg2.L"}, {"Leg2.L", "Foot.L"},
      {"CorpseToArm.R", "Arm1.R"}, {"Arm1.R", "Arm2.R"}, {"Leg1.R", "Leg2.R"}, {"Leg2.R", "Foot.R"}};
  for (const Target& target : Targets(source)) {
    const Skeleton& ts = target.file.skeleton;
    const Result<Retarget> rig = BuildRetarget(source, ts, target.map);
    ASSERT_TRUE(rig.ok()) << rig.message();
    const Motion out = RetargetClip(*rig, *cmu->motion);
    const glm::dmat3 c =
        ConversionMatrix(source.axes(), ts.axes()) / (ts.axes().units_per_meter / source.axes().units_per_meter);
    double worst = 0;
    for (size_t f = 0; f < out.frame_count(); f += 5) {
      const std::vector<glm::dvec3> sp =
          test::WorldPositions(source, test::ToDouble(cmu->motion->Frame(f)), glm::dvec3(0));
      const std::vector<glm::dvec3> tp = test::WorldPositions(ts, test::ToDouble(out.Frame(f)), glm::dvec3(0));
      for (const auto& [from, to] : bones) {
        const int a = ts.Find(from), b = ts.Find(to);
        ASSERT_GE(a, 0);
        ASSERT_GE(b, 0);
        const int sa = target.map.source_of_target[static_cast<size_t>(a)],
                  sb = target.map.source_of_target[static_cast<size_t>(b)];
        ASSERT_GE(sa, 0) << from;
        ASSERT_GE(sb, 0) << to;
        worst = std::max(worst, AngleDeg(tp[static_cast<size_t>(b)] - tp[static_cast<size_t>(a)],
                                         c * (sp[static_cast<size_t>(sb)] - sp[static_cast<size_t>(sa)])));
      }
    }
    EXPECT_LT(worst, 1.0) << target.label << ": degrees";
    RecordProperty("worst_bone_degrees_" + target.label, testing::PrintToString(worst));
    // Alignment does the work: the capture's rest thighs splay outwards, the avatar's hang straight.
    const RestPose sr = ComputeRestPose(source), tr = ComputeRestPose(ts);
    const int a = ts.Find("Leg1.L"), b = ts.Find("Leg2.L");
    const int sa = target.map.source_of_target[static_cast<size_t>(a)],
              sb = target.map.source_of_target[static_cast<size_t>(b)];
    EXPECT_GT(AngleDeg(tr.world_position[static_cast<size_t>(b)] - tr.world_position[static_cast<size_t>(a)],
                       c * (sr.world_position[static_cast<size_t>(sb)] - sr.world_position[static_cast<size_t>(sa)])),
              10.0);
  }
}

}  // namespace
}  // namespace animera
