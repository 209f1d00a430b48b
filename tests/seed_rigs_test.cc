// SPDX-License-Identifier: MIT
//
// The seed's case as test data: an iPi Soft source skeleton (BVH: no rest rotations) and a Maya
// HumanIK target whose joints follow Maya's convention (X along the bone), with different proportions.
// A real capture is carried onto the iPi skeleton and from there onto HumanIK; the HumanIK character's
// bones must point where the iPi character's do, in every frame.
#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "io/bvh.h"
#include "io/skeleton_file.h"
#include "io/formats.h"
#include "rig/retarget_clip.h"
#include "oracle.h"
#include "rig/retarget_builder.h"
#include "test_support.h"

namespace animera {
namespace {

double AngleDeg(glm::dvec3 a, glm::dvec3 b) {
  return std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0, 1.0)) * 57.29577951308232;
}

struct SeedRigs {
  Skeleton ipi, humanik;
};
SeedRigs Load() {
  Result<BvhFile> ipi = LoadBvh(test::BuiltinCharacter("ipi.bvh"));
  EXPECT_TRUE(ipi.ok()) << ipi.message();
  Result<SkeletonFile> humanik = LoadSkeletonFile(test::BuiltinCharacter("humanik.skel"));
  EXPECT_TRUE(humanik.ok()) << humanik.message();
  return {std::move(ipi->skeleton), std::move(humanik->skeleton)};
}

// Per joint the child its bone runs to: its only child, or for branch joints the spine child.
std::vector<int> BoneChild(const Skeleton& s, const std::vector<std::string>& spine_children) {
  std::vector<int> child(s.size(), -1);
  for (size_t j = 1; j < s.size(); ++j) {
    const int p = s[j].parent;
    if (child[p] == -1) child[p] = static_cast<int>(j);
    else child[p] = -2;  // a branch
  }
  for (size_t j = 0; j < s.size(); ++j) {
    if (child[j] == -2) {
      child[j] = -1;
      for (const std::string& name : spine_children) {
        const int c = s.Find(name);
        if (c >= 0 && s[c].parent == static_cast<int>(j)) child[j] = c;
      }
    }
  }
  return child;
}

TEST(SeedRigs, HumanIkJointsFollowMayaConventionXAlongTheBone) {
  const SeedRigs rigs = Load();
  const RestPose rest = ComputeRestPose(rigs.humanik);
  const std::vector<int> child = BoneChild(rigs.humanik, {"Spine", "Neck"});
  size_t checked = 0;
  for (size_t j = 0; j < rigs.humanik.size(); ++j) {
    if (child[j] >= 0) {
      const glm::dvec3 bone = rest.world_position[child[j]] - rest.world_position[j];
      EXPECT_LT(AngleDeg(rest.world_rotation[j] * glm::dvec3(1, 0, 0), bone), 1e-4) << rigs.humanik[j].name;
      ++checked;
    } else if (rigs.humanik[j].end_site) {
      EXPECT_LT(AngleDeg(glm::dvec3(1, 0, 0), glm::dvec3(*rigs.humanik[j].end_site)), 1e-4) << rigs.humanik[j].name;
      ++checked;
    }
  }
  EXPECT_EQ(checked, rigs.humanik.size());
  // And the axes differ from the iPi source's (identity), which is the whole problem.
  EXPECT_GT(AngleBetween(rigs.humanik[0].rest_rotation, kIdentityQuat), 1.0);
}

TEST(SeedRigs, AutoMapCoversEveryJoint) {
  const SeedRigs rigs = Load();
  const JointMap map = AutoJointMap(rigs.ipi, rigs.humanik);
  const Retarget rig = BuildRetarget(rigs.ipi, rigs.humanik, map).value();
  EXPECT_EQ(rig.coverage.mapped.size(), rigs.humanik.size()) << rig.coverage.Format();
  EXPECT_TRUE(rig.coverage.unused_sources.empty()) << rig.coverage.Format();
  EXPECT_EQ(map.source_of_target[rigs.humanik.Find("LeftArm")], rigs.ipi.Find("LShoulder"));
  EXPECT_EQ(map.source_of_target[rigs.humanik.Find("Spine2")], rigs.ipi.Find("Chest"));
}

TEST(SeedRigs, RealCaptureKeepsWorldBoneDirectionsAcrossDifferentJointAxes) {
  const SeedRigs rigs = Load();
  Result<BvhFile> cmu = LoadBvh(test::Capture("01_01.bvh"));
  ASSERT_TRUE(cmu.ok()) << cmu.message();
  // The capture onto the iPi skeleton first (the seed's source), then iPi -> HumanIK.
  const Retarget to_ipi = BuildRetarget(cmu->skeleton, rigs.ipi, AutoJointMap(cmu->skeleton, rigs.ipi)).value();
  const Motion ipi_motion = RetargetClip(to_ipi, cmu->motion);
  const Retarget to_humanik = BuildRetarget(rigs.ipi, rigs.humanik, AutoJointMap(rigs.ipi, rigs.humanik)).value();
  const Motion humanik_motion = RetargetClip(to_humanik, ipi_motion);

  const std::vector<int>& map = AutoJointMap(rigs.ipi, rigs.humanik).source_of_target;
  const std::vector<int> child = BoneChild(rigs.humanik, {"Spine", "Neck"});
  double worst = 0, naive_worst = 0;
  size_t bones = 0;
  for (size_t f = 0; f < ipi_motion.frame_count(); f += 7) {
    const std::vector<glm::dvec3> ip = test::WorldPositions(rigs.ipi, test::ToDouble(ipi_motion.Frame(f)), glm::dvec3(0));
    const std::vector<glm::dvec3> hp = test::WorldPositions(rigs.humanik, test::ToDouble(humanik_motion.Frame(f)), glm::dvec3(0));
    const std::vector<glm::dmat3> hw = test::WorldRotations(rigs.humanik, test::ToDouble(humanik_motion.Frame(f)));
    // Copying the keyframes across unchanged, the mistake the seed warns of.
    std::vector<glm::dquat> copied = test::ToDouble(ipi_motion.Frame(f));
    for (size_t j = 0; j < rigs.humanik.size(); ++j) copied[j] = ToGlmD(rigs.humanik[j].rest_rotation) * copied[map[j]];
    copied.resize(rigs.humanik.size());
    const std::vector<glm::dvec3> np = test::WorldPositions(rigs.humanik, copied, glm::dvec3(0));
    for (size_t j = 0; j < rigs.humanik.size(); ++j) {
      if (child[j] < 0) continue;
      const glm::dvec3 source_bone = ip[map[child[j]]] - ip[map[j]];
      const glm::dvec3 target_bone = hp[child[j]] - hp[j];
      worst = std::max(worst, AngleDeg(target_bone, source_bone));
      // Maya's convention holds in motion too: the joint's X axis is its bone.
      worst = std::max(worst, AngleDeg(hw[j] * glm::dvec3(1, 0, 0), source_bone));
      naive_worst = std::max(naive_worst, AngleDeg(np[child[j]] - np[j], source_bone));
      ++bones;
    }
  }
  EXPECT_LT(worst, 0.05) << "degrees";
  EXPECT_GT(naive_worst, 30.0) << "copying keyframes should visibly fail, or this test proves nothing";
  EXPECT_GT(bones, 5000u);
}

}  // namespace
}  // namespace animera
