// SPDX-License-Identifier: MIT
//
// Real captures (CMU 01_01, 01_03 from assimp-testmodels) retargeted onto the Boxing_Toes skeleton:
// different names, a different spine, different bone lengths and rest directions.
#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "io/bvh.h"
#include "rig/retarget_clip.h"
#include "oracle.h"
#include "rig/retarget_builder.h"
#include "test_support.h"

namespace animera {
namespace {

double AngleDeg(glm::dvec3 a, glm::dvec3 b) {
  return std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0, 1.0)) * 57.29577951308232;
}
double AngleBetweenMatrices(const glm::dmat3& a, const glm::dmat3& b) {
  return AngleBetween(glm::quat_cast(a), glm::quat_cast(b));
}

struct Pair {
  BvhFile source, target;
  JointMap map;
};
Pair LoadPair(const std::string& capture) {
  Result<BvhFile> source = LoadBvh(test::Capture(capture));
  Result<BvhFile> target = LoadBvh(test::Capture("Boxing_Toes.bvh"));
  EXPECT_TRUE(source.ok() && target.ok());
  JointMap map = AutoJointMap(source->skeleton, target->skeleton);
  return {std::move(*source), std::move(*target), std::move(map)};
}

TEST(Captures, CmuToBoxingCoverage) {
  const Pair p = LoadPair("01_01.bvh");
  const Retarget rig = BuildRetarget(p.source.skeleton, p.target.skeleton, p.map).value();
  const Coverage& c = rig.coverage;
  EXPECT_EQ(c.mapped.size(), 21u);
  EXPECT_TRUE(c.unmapped_targets.empty());
  // CMU's extra joints: LowerBack, Neck1 and the hip joints fold into chains; only the hands' extras
  // are read by nothing.
  EXPECT_EQ(c.unused_sources, (std::vector<std::string>{"LeftFingerBase", "LFingers", "LThumb", "RightFingerBase",
                                                          "RFingers", "RThumb"}));
  ASSERT_EQ(c.chains.size(), 4u);
  EXPECT_EQ(c.chains[0].first, "Ab");
  EXPECT_EQ(c.chains[0].second, (std::vector<std::string>{"LowerBack", "Spine"}));
  // Hip heights: CMU's hips stand 1.79 + 6.73 + 7.04 + 0.43 (+ toe end) above its lowest point, Boxing's
  // 42.2 + 43.4 + 6.5 above its toes; the scale is their ratio (CMU is in its own small units).
  EXPECT_GT(rig.root_scale, 5.0);
  EXPECT_LT(rig.root_scale, 6.0);
}

// Both skeletons have identity rest rotations, so without alignment each mapped target joint's world
// rotation must equal its source joint's, frame by frame.
TEST(Captures, WithoutAlignmentMappedWorldRotationsEqualTheSource) {
  for (const char* capture : {"01_01.bvh", "01_03.bvh"}) {
    const Pair p = LoadPair(capture);
    RetargetOptions options;
    options.align_rest_pose = false;
    const Retarget rig = BuildRetarget(p.source.skeleton, p.target.skeleton, p.map, options).value();
    const Motion out = RetargetClip(rig, p.source.motion);
    ASSERT_EQ(out.frame_count(), p.source.motion.frame_count());
    double worst = 0;
    for (size_t f = 0; f < out.frame_count(); f += 3) {
      const std::vector<glm::dmat3> s = test::WorldRotations(p.source.skeleton, test::ToDouble(p.source.motion.Frame(f)));
      const std::vector<glm::dmat3> t = test::WorldRotations(p.target.skeleton, test::ToDouble(out.Frame(f)));
      for (size_t j = 0; j < t.size(); ++j) worst = std::max(worst, AngleBetweenMatrices(t[j], s[p.map.source_of_target[j]]));
    }
    EXPECT_LT(worst, 2e-5) << capture << ": radians";
    RecordProperty(std::string("worst_world_radians_") + capture, std::to_string(worst));
  }
}

// With alignment, Boxing's straight legs and level collar bones take the CMU rest directions, and every
// limb bone then points where the source's does, in every frame.
TEST(Captures, WithAlignmentLimbBoneDirectionsAgreeWithinOneDegree) {
  const std::vector<std::pair<const char*, const char*>> bones = {
      {"LeftCollar", "LeftShoulder"}, {"LeftShoulder", "LeftElbow"}, {"LeftElbow", "LeftWrist"},
      {"RightCollar", "RightShoulder"}, {"RightShoulder", "RightElbow"}, {"RightElbow", "RightWrist"},
      {"LeftHip", "LeftKnee"}, {"LeftKnee", "LeftAnkle"}, {"LeftAnkle", "LeftToes"},
      {"RightHip", "RightKnee"}, {"RightKnee", "RightAnkle"}, {"RightAnkle", "RightToes"}, {"Ab", "Chest"}};
  for (const char* capture : {"01_01.bvh", "01_03.bvh"}) {
    const Pair p = LoadPair(capture);
    const Retarget rig = BuildRetarget(p.source.skeleton, p.target.skeleton, p.map).value();
    const Motion out = RetargetClip(rig, p.source.motion);
    double worst = 0, unaligned_rest = 0;
    const Skeleton& ts = p.target.skeleton;
    for (size_t f = 0; f < out.frame_count(); f += 3) {
      const std::vector<glm::dvec3> sp = test::WorldPositions(p.source.skeleton, test::ToDouble(p.source.motion.Frame(f)), glm::dvec3(0));
      const std::vector<glm::dvec3> tp = test::WorldPositions(ts, test::ToDouble(out.Frame(f)), glm::dvec3(0));
      for (const auto& [from, to] : bones) {
        const int a = ts.Find(from), b = ts.Find(to);
        const int sa = p.map.source_of_target[a], sb = p.map.source_of_target[b];
        worst = std::max(worst, AngleDeg(tp[b] - tp[a], sp[sb] - sp[sa]));
      }
    }
    // The rest poses really differ (CMU's legs splay outwards, Boxing's hang straight), so alignment is
    // doing the work.
    const RestPose sr = ComputeRestPose(p.source.skeleton), tr = ComputeRestPose(ts);
    const int thigh = ts.Find("LeftHip"), knee = ts.Find("LeftKnee");
    unaligned_rest = AngleDeg(tr.world_position[knee] - tr.world_position[thigh],
                              sr.world_position[p.map.source_of_target[knee]] - sr.world_position[p.map.source_of_target[thigh]]);
    EXPECT_LT(worst, 1.0) << capture << ": degrees";
    RecordProperty(std::string("worst_bone_degrees_") + capture, std::to_string(worst));
    EXPECT_GT(unaligned_rest, 10.0) << "degrees between the rest thighs";
  }
}

// Boxing's Neck -> Head bone reads CMU's Neck -> Neck1 -> Head, bent at Neck1 with length on both sides: no
// rotation of one frame keeps a straight bone on it, and the miss stays within the angle Neck1 turns.
TEST(Captures, BoxingNeckMissesTheBentCmuNeckByAtMostNeck1sTurn) {
  const Pair p = LoadPair("01_01.bvh");
  const Retarget rig = BuildRetarget(p.source.skeleton, p.target.skeleton, p.map).value();
  const Motion out = RetargetClip(rig, p.source.motion);
  const Skeleton& ts = p.target.skeleton;
  const int neck = ts.Find("Neck"), head = ts.Find("Head"), neck1 = p.source.skeleton.Find("Neck1");
  const int source_neck = p.map.source_of_target[neck], source_head = p.map.source_of_target[head];
  double worst = 0, sum = 0, worst_turn = 0;
  for (size_t f = 0; f < out.frame_count(); ++f) {
    const std::vector<glm::dvec3> sp = test::WorldPositions(p.source.skeleton, test::ToDouble(p.source.motion.Frame(f)), glm::dvec3(0));
    const std::vector<glm::dvec3> tp = test::WorldPositions(ts, test::ToDouble(out.Frame(f)), glm::dvec3(0));
    const double miss = AngleDeg(tp[head] - tp[neck], sp[source_head] - sp[source_neck]);
    const double turn = 2 * std::acos(std::min(1.0, std::abs(static_cast<double>(p.source.motion.Frame(f)[neck1].w)))) * 57.29577951308232;
    ASSERT_LE(miss, turn + 1e-3) << "frame " << f;
    worst = std::max(worst, miss);
    worst_turn = std::max(worst_turn, turn);
    sum += miss;
  }
  RecordProperty("worst_neck_miss_degrees", std::to_string(worst));
  RecordProperty("mean_neck_miss_degrees", std::to_string(sum / static_cast<double>(out.frame_count())));
  RecordProperty("worst_neck1_turn_degrees", std::to_string(worst_turn));
  EXPECT_GT(worst, 10.0);  // the bend is real in this capture: the narrowed promise in docs/math.md matters
}

TEST(Captures, RootTranslationPutsTheTargetHipsAtScaledHeight) {
  const Pair p = LoadPair("01_01.bvh");
  const Retarget rig = BuildRetarget(p.source.skeleton, p.target.skeleton, p.map).value();
  const Motion out = RetargetClip(rig, p.source.motion);
  EXPECT_EQ(out.translated_joint, 0u);  // Boxing's root is its hips
  for (size_t f = 0; f < out.frame_count(); f += 100) {
    const Vec3 s = p.source.motion.root_positions[f], t = out.root_positions[f];
    EXPECT_NEAR(t.x, s.x * rig.root_scale, 1e-3);
    EXPECT_NEAR(t.y, s.y * rig.root_scale, 1e-3);
    EXPECT_NEAR(t.z, s.z * rig.root_scale, 1e-3);
  }
  // Hand-checked: frame 0 of 01_01 has the hips at (9.3722, 17.8693, -17.3198).
  EXPECT_NEAR(p.source.motion.root_positions[0].y, 17.8693f, 1e-4);
  // Boxing's own capture holds its hips 91.75 above the floor; ours land within a few centimetres.
  EXPECT_NEAR(out.root_positions[0].y, 91.75f, 3.0f);
}

}  // namespace
}  // namespace animera
