// SPDX-License-Identifier: MIT
//
// Retarget builder behaviour beyond the oracle: rest-pose alignment, root scaling, handedness, coverage and
// the errors it reports.
#include <algorithm>
#include <random>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "kernel/retarget_job.h"
#include "oracle.h"
#include "random_rig.h"
#include "rig/retarget_builder.h"
#include "test_support.h"

namespace animera {
namespace {

const double kHalfPi = 1.5707963267948966;

std::vector<Quat> RunRetarget(const Retarget& rig, std::span<const Quat> source, Vec3 root_in = Vec3(0), Vec3* root_out = nullptr) {
  std::vector<Quat> target(rig.table.target_joint_count);
  EXPECT_TRUE((RetargetJob{&rig.table, source, root_in, target, root_out}.Run()));
  return target;
}

double AngleDeg(glm::dvec3 a, glm::dvec3 b) {
  return std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0, 1.0)) * 57.29577951308232;
}

// Hips -> Arm -> Hand. The source holds its arm out along +X (T-pose); the target's arm hangs 45 degrees
// down (A-pose) and its joints have their own axes.
struct PosePair {
  Skeleton source, target;
  JointMap map{{0, 1, 2}, "by index"};
};
PosePair TPoseAndAPose() {
  PosePair p;
  SkeletonBuilder s("tpose");
  s.Add("Hips", "", Vec3(0, 10, 0));
  s.Add("Arm", "Hips", Vec3(1, 5, 0));
  s.Add("Hand", "Arm", Vec3(3, 0, 0));
  p.source = std::move(s.Build().value());
  SkeletonBuilder t("apose");
  t.Add("pelvis", "", Vec3(0, 20, 0), FromGlm(glm::angleAxis(0.4, glm::dvec3(0, 1, 0))));
  // Offsets are in the parent's frame: build the A-pose world layout, then express it locally.
  const glm::dquat pelvis = glm::angleAxis(0.4, glm::dvec3(0, 1, 0));
  const glm::dquat arm_world = glm::angleAxis(-0.7, glm::dvec3(1, 0, 0));
  const glm::dvec3 arm_dir_world = glm::normalize(glm::dvec3(1, -1, 0));
  t.Add("upperarm", "pelvis", Vec3(glm::conjugate(pelvis) * glm::dvec3(2, 10, 0)),
        FromGlm(glm::conjugate(pelvis) * arm_world));
  t.Add("hand", "upperarm", Vec3(glm::conjugate(arm_world) * (6.0 * arm_dir_world)));
  p.target = std::move(t.Build().value());
  return p;
}

TEST(RigBuilder, AlignmentTurnsAPoseTargetIntoTheSourceTPose) {
  const PosePair p = TPoseAndAPose();
  const Retarget rig = BuildRetarget(p.source, p.target, p.map).value();
  std::vector<Quat> rest(3, kIdentityQuat);
  const std::vector<Quat> out = RunRetarget(rig, rest);
  const std::vector<glm::dvec3> tp = test::WorldPositions(p.target, test::ToDouble(out), glm::dvec3(0, 20, 0));
  EXPECT_LT(AngleDeg(tp[2] - tp[1], glm::dvec3(1, 0, 0)), 1e-4);  // the arm now points along +X
  // Without alignment the rest pose passes through unchanged: the arm still hangs at 45 degrees.
  RetargetOptions off;
  off.align_rest_pose = false;
  const Retarget plain = BuildRetarget(p.source, p.target, p.map, off).value();
  const std::vector<glm::dvec3> pp = test::WorldPositions(p.target, test::ToDouble(RunRetarget(plain, rest)), glm::dvec3(0, 20, 0));
  EXPECT_NEAR(AngleDeg(pp[2] - pp[1], glm::dvec3(1, 0, 0)), 45.0, 1e-4);
}

TEST(RigBuilder, AlignedTargetBonesFollowSourceBonesInMotion) {
  const PosePair p = TPoseAndAPose();
  const Retarget rig = BuildRetarget(p.source, p.target, p.map).value();
  std::mt19937 rng(5);
  for (int i = 0; i < 50; ++i) {
    const std::vector<Quat> pose = test::RandomPose(rng, 3);
    const std::vector<glm::dvec3> sp = test::WorldPositions(p.source, test::ToDouble(pose), glm::dvec3(0));
    const std::vector<glm::dvec3> tp = test::WorldPositions(p.target, test::ToDouble(RunRetarget(rig, pose)), glm::dvec3(0));
    EXPECT_LT(AngleDeg(tp[2] - tp[1], sp[2] - sp[1]), 1e-3) << "pose " << i;
  }
}

TEST(RigBuilder, AlignmentMatchesEverySingleChildBoneOnRandomRigs) {
  std::mt19937 rng(6);
  size_t bones = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const test::RandomRig r = test::MakeRandomRig(rng);
    const Retarget rig = BuildRetarget(r.source, r.target, r.map).value();
    std::vector<glm::dquat> source_rest, target_aligned;
    for (const Joint& j : r.source.joints()) source_rest.push_back(ToGlmD(j.rest_rotation));
    for (const Quat& q : rig.target_rest_local) target_aligned.push_back(ToGlmD(q));
    const std::vector<glm::dvec3> sp = test::WorldPositions(r.source, source_rest, glm::dvec3(0));
    const std::vector<glm::dvec3> tp = test::WorldPositions(r.target, target_aligned, glm::dvec3(0));
    const std::vector<int>& m = r.map.source_of_target;
    for (size_t j = 0; j < r.target.size(); ++j) {
      if (m[j] < 0) continue;
      // The mapped joints whose nearest mapped ancestor is j, on other source joints.
      std::vector<size_t> next;
      for (size_t c = j + 1; c < r.target.size(); ++c) {
        int a = r.target[c].parent;
        while (a != kNoParent && m[a] < 0) a = r.target[a].parent;
        if (m[c] >= 0 && a == static_cast<int>(j) && m[c] != m[j]) next.push_back(c);
      }
      if (next.size() != 1) continue;
      const glm::dvec3 t = tp[next[0]] - tp[j], s = sp[m[next[0]]] - sp[m[j]];
      if (glm::length(t) < 1e-6 || glm::length(s) < 1e-6) continue;
      ASSERT_LT(AngleDeg(t, s), 1e-3) << "trial " << trial << " joint " << r.target[j].name;
      ++bones;
    }
  }
  EXPECT_GT(bones, 1000u);
}

// Each mapped target joint with exactly one mapped joint below it on another source joint, with that joint.
std::vector<std::pair<size_t, size_t>> SingleChildBones(const Skeleton& target, const std::vector<int>& m) {
  std::vector<std::pair<size_t, size_t>> bones;
  for (size_t j = 0; j < target.size(); ++j) {
    if (m[j] < 0) continue;
    std::vector<size_t> next;
    for (size_t c = j + 1; c < target.size(); ++c) {
      int a = target[c].parent;
      while (a != kNoParent && m[a] < 0) a = target[a].parent;
      if (m[c] >= 0 && a == static_cast<int>(j) && m[c] != m[j]) next.push_back(c);
    }
    if (next.size() == 1) bones.emplace_back(j, next[0]);
  }
  return bones;
}

// The largest angle, over random poses, between a single-child target bone and its source bone.
double WorstBoneAngleDeg(const Skeleton& source, const Skeleton& target, const std::vector<int>& m, std::mt19937& rng,
                         int poses, size_t* bones_checked = nullptr) {
  const Retarget rig = BuildRetarget(source, target, JointMap{m, "given"}).value();
  double worst = 0;
  for (int i = 0; i < poses; ++i) {
    const std::vector<Quat> pose = test::RandomPose(rng, source.size());
    const std::vector<glm::dvec3> sp = test::WorldPositions(source, test::ToDouble(pose), glm::dvec3(0));
    const std::vector<glm::dvec3> tp = test::WorldPositions(target, test::ToDouble(RunRetarget(rig, pose)), glm::dvec3(0));
    for (const auto& [j, next] : SingleChildBones(target, m)) {
      const glm::dvec3 t = tp[next] - tp[j], s = sp[m[next]] - sp[m[j]];
      if (glm::length(t) < 1e-6 || glm::length(s) < 1e-6) continue;
      worst = std::max(worst, AngleDeg(t, s));
      if (bones_checked != nullptr) ++*bones_checked;
    }
  }
  return worst;
}

TEST(RigBuilder, SingleChildBonesFollowThroughSkippedJointsOfNoLength) {
  // CMU's hand: LeftFingerBase sits on LeftHand (no offset) and rotates; the bone LeftHand -> LFingers is
  // rigid in LeftFingerBase's frame, so the target hand must turn with LeftFingerBase too.
  SkeletonBuilder s("cmu hand");
  s.Add("LeftHand", "", Vec3(0));
  s.Add("LeftFingerBase", "LeftHand", Vec3(0));
  s.Add("LFingers", "LeftFingerBase", Vec3(0.7f, 0, 0));
  SkeletonBuilder t("game hand");
  t.Add("hand", "", Vec3(0), FromGlm(glm::angleAxis(0.3, glm::normalize(glm::dvec3(1, 2, 3)))));
  t.Add("fingers", "hand", Vec3(0, 1, 0.2f));
  const Skeleton source = std::move(s.Build().value()), target = std::move(t.Build().value());
  std::mt19937 rng(13);
  EXPECT_LT(WorstBoneAngleDeg(source, target, {0, 2}, rng, 50), 1e-3);
  const Retarget rig = BuildRetarget(source, target, JointMap{{0, 2}, "given"}).value();
  ASSERT_EQ(rig.coverage.chains.size(), 1u);
  EXPECT_EQ(rig.coverage.chains[0].second, (std::vector<std::string>{"LeftHand", "LeftFingerBase"}));

  // A twist bone on the hand's own source joint carries the thumb, beside the fingers: the thumb reads
  // LThumb, off the LeftFingerBase chain, so the hand keeps reading LeftHand alone.
  SkeletonBuilder st("cmu hand with thumb");
  st.Add("LeftHand", "", Vec3(0));
  st.Add("LeftFingerBase", "LeftHand", Vec3(0));
  st.Add("LFingers", "LeftFingerBase", Vec3(0.7f, 0, 0));
  st.Add("LThumb", "LeftHand", Vec3(0.2f, 0.2f, 0));
  SkeletonBuilder tt("game hand with twist");
  tt.Add("hand", "", Vec3(0));
  tt.Add("hand_twist", "hand", Vec3(0.1f, 0, 0));
  tt.Add("thumb", "hand_twist", Vec3(0.1f, 0.2f, 0));
  tt.Add("fingers", "hand", Vec3(0.8f, 0, 0));
  const Skeleton thumbed = std::move(st.Build().value()), twisted = std::move(tt.Build().value());
  Result<Retarget> off_chain = BuildRetarget(thumbed, twisted, JointMap{{0, 0, 3, 2}, "twist and thumb"});
  ASSERT_TRUE(off_chain.ok()) << off_chain.message();
  EXPECT_EQ(off_chain->coverage.chains,
            (std::vector<std::pair<std::string, std::vector<std::string>>>{{"fingers", {"LeftFingerBase", "LFingers"}}}));

  // Random rigs whose skipped source joints add no length: every single-child bone follows in every pose.
  test::RandomRigOptions rigid;
  rigid.unread_source_length = false;
  size_t bones = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const test::RandomRig r = test::MakeRandomRig(rng, rigid);
    ASSERT_LT(WorstBoneAngleDeg(r.source, r.target, r.map.source_of_target, rng, 5, &bones), 1e-3) << "trial " << trial;
  }
  EXPECT_GT(bones, 1000u);
}

TEST(RigBuilder, ABoneBentAtASkippedJointIsOffByAtMostItsBend) {
  // CMU's neck: Neck -> Neck1 -> Head, two segments of about equal length. No rotation of one frame keeps
  // a straight target bone on both, so the target neck turns with Neck and misses by less than Neck1 turns.
  SkeletonBuilder s("cmu neck");
  s.Add("Neck", "", Vec3(0));
  s.Add("Neck1", "Neck", Vec3(-0.0542f, 1.7462f, 0.1720f));
  s.Add("Head", "Neck1", Vec3(0.1041f, 1.7614f, -0.1240f));
  SkeletonBuilder t("game neck");
  t.Add("neck", "", Vec3(0));
  t.Add("head", "neck", Vec3(0, 3, 0));
  const Skeleton source = std::move(s.Build().value()), target = std::move(t.Build().value());
  const Retarget rig = BuildRetarget(source, target, JointMap{{0, 2}, "given"}).value();
  std::mt19937 rng(14);
  double worst_share = 0;
  for (int i = 0; i < 500; ++i) {
    const std::vector<Quat> pose = test::RandomPose(rng, 3);
    const double bend = 2 * std::acos(std::min(1.0, std::abs(static_cast<double>(pose[1].w)))) * 57.29577951308232;
    const std::vector<glm::dvec3> sp = test::WorldPositions(source, test::ToDouble(pose), glm::dvec3(0));
    const std::vector<glm::dvec3> tp = test::WorldPositions(target, test::ToDouble(RunRetarget(rig, pose)), glm::dvec3(0));
    const double miss = AngleDeg(tp[1] - tp[0], sp[2] - sp[0]);
    ASSERT_LE(miss, bend + 1e-3) << "pose " << i;
    if (bend > 1) worst_share = std::max(worst_share, miss / bend);
  }
  RecordProperty("worst_miss_per_bend", std::to_string(worst_share));
  EXPECT_LT(worst_share, 0.55);  // about half: the bend moves only the upper of two equal segments
  EXPECT_GT(worst_share, 0.4);
}

TEST(RigBuilder, RootMotionHangsWhereEveryMappedJointHangsAndALeglessSourceScalesBySpread) {
  // castle-game-engine's avatar onto CMU: only the feet and the neck pair up, all hanging from the
  // unmapped hips; the topmost mapped joint, a foot a micrometre above the other, would be no measure
  // of the character's size, and root motion on it would leave the rest of the body at rest.
  SkeletonBuilder s("avatar");
  s.Add("Corpse", "", Vec3(0, 1.6f, 0));
  s.Add("Neck", "Corpse", Vec3(0, 0.5f, 0));
  s.Add("Foot.L", "Corpse", Vec3(0.1f, -1.6f, 0));
  s.Add("Foot.R", "Corpse", Vec3(-0.1f, -1.600001f, 0));
  SkeletonBuilder t("cmu");
  t.Add("Hips", "", Vec3(0, 17, 0));
  t.Add("LeftFoot", "Hips", Vec3(2, -17, 0));
  t.Add("LeftToe", "LeftFoot", Vec3(0, -1, 2));
  t.Add("RightFoot", "Hips", Vec3(-2, -17, 0));
  t.Add("Neck", "Hips", Vec3(0, 20, 0));
  const Skeleton source = std::move(s.Build().value()), target = std::move(t.Build().value());
  Result<Retarget> rig = BuildRetarget(source, target, JointMap{{-1, 2, -1, 3, 1}, "feet and neck"});
  ASSERT_TRUE(rig.ok()) << rig.message();
  EXPECT_EQ(rig->table.root.target_joint, 0) << "the hips, which every mapped joint hangs from";
  EXPECT_EQ(rig->root_source, 0) << "following the source's Corpse, which its mapped joints hang from";
  // Both stand as hips do: the ratio of their heights above the lowest point (the target's toe end at
  // -1, the source's right foot a micrometre below 0).
  EXPECT_NEAR(rig->root_scale, 18.0 / 1.600001, 1e-4);

  // A VMC performer that sends only its upper body: hips with nothing below them, onto a character with legs.
  SkeletonBuilder upper("upper body");
  upper.Add("Hips", "", Vec3(0));
  upper.Add("Spine", "Hips", Vec3(0, 0.1f, 0));
  upper.Add("Head", "Spine", Vec3(0, 0.5f, 0));
  SkeletonBuilder whole("whole body");
  whole.Add("Hips", "", Vec3(0, 1, 0));
  whole.Add("Spine", "Hips", Vec3(0, 0.2f, 0));
  whole.Add("Head", "Spine", Vec3(0, 0.8f, 0));
  whole.Add("Foot", "Hips", Vec3(0, -1, 0));
  const Skeleton upper_body = std::move(upper.Build().value()), whole_body = std::move(whole.Build().value());
  Result<Retarget> legless = BuildRetarget(upper_body, whole_body, JointMap{{0, 1, 2, -1}, "upper body"});
  ASSERT_TRUE(legless.ok()) << legless.message();
  EXPECT_NEAR(legless->root_scale, (0.2 + 1.0) / (0.1 + 0.6), 1e-6);
}

TEST(RigBuilder, RootTranslationScalesByHipHeight) {
  // Source legs 1 long, target legs 2.5 long: hips at height 1 and 2.5 above the lowest joint.
  SkeletonBuilder s("short");
  s.Add("Hips", "", Vec3(0, 0, 0));
  s.Add("Foot", "Hips", Vec3(0, -1, 0));
  SkeletonBuilder t("tall");
  t.Add("root", "", Vec3(0, 0, 0));
  t.Add("pelvis", "root", Vec3(0, 2.5f, 0));
  t.Add("foot", "pelvis", Vec3(0, -2.5f, 0));
  const Skeleton source = std::move(s.Build().value()), target = std::move(t.Build().value());
  const JointMap map{{-1, 0, 1}, "by hand"};
  const Retarget rig = BuildRetarget(source, target, map).value();
  EXPECT_NEAR(rig.root_scale, 2.5, 1e-6);
  EXPECT_EQ(rig.table.root.target_joint, 1);  // pelvis: the topmost mapped joint
  Vec3 root(0.0f);
  RunRetarget(rig, std::vector<Quat>(2, kIdentityQuat), Vec3(4, 1, -2), &root);
  EXPECT_NEAR(root.x, 10.0f, 1e-5);
  EXPECT_NEAR(root.y, 2.5f, 1e-5);
  EXPECT_NEAR(root.z, -5.0f, 1e-5);
  RetargetOptions fixed;
  fixed.root_scale = 1.0;
  RunRetarget(BuildRetarget(source, target, map, fixed).value(), std::vector<Quat>(2, kIdentityQuat), Vec3(4, 1, -2), &root);
  EXPECT_NEAR(root.x, 4.0f, 1e-5);
}

TEST(RigBuilder, HandednessFlipIsAMirrorNotARotation) {
  // A right-handed Y-up source (BVH) turns 90 degrees to its left about Y; a left-handed Unity target
  // sees the same turn as -90 degrees about Y, and a mirror flag on the table rather than in A and C.
  SkeletonBuilder s("bvh");
  s.Add("Hips", "", Vec3(0));
  SkeletonBuilder t("unity");
  t.SetAxes(ParseAxisConvention("unity").value());
  t.Add("Hips", "", Vec3(0));
  const Skeleton source = std::move(s.Build().value()), target = std::move(t.Build().value());
  const Retarget rig = BuildRetarget(source, target, JointMap{{0}, "one"}).value();
  EXPECT_TRUE(rig.table.mirror);
  const Quat left_turn = FromGlm(glm::angleAxis(kHalfPi, glm::dvec3(0, 1, 0)));
  const std::vector<Quat> out = RunRetarget(rig, std::vector<Quat>{left_turn});
  EXPECT_TRUE(test::RotationNear(out[0], FromGlm(glm::angleAxis(-kHalfPi, glm::dvec3(0, 1, 0))), 1e-6));
  // Same handedness: no mirror.
  EXPECT_FALSE(BuildRetarget(source, source, JointMap{{0}, "one"}).value().table.mirror);
}

TEST(RigBuilder, UpAxisConversionTurnsYUpIntoZUp) {
  SkeletonBuilder s("bvh");
  s.Add("Hips", "", Vec3(0));
  SkeletonBuilder t("blender");
  t.SetAxes(ParseAxisConvention("blender").value());
  t.Add("Hips", "", Vec3(0));
  const Skeleton source = std::move(s.Build().value()), target = std::move(t.Build().value());
  const Retarget rig = BuildRetarget(source, target, JointMap{{0}, "one"}).value();
  EXPECT_FALSE(rig.table.mirror);  // both right-handed
  // A turn about the source's up (Y) is a turn about the target's up (Z), same sense.
  const std::vector<Quat> out = RunRetarget(rig, std::vector<Quat>{FromGlm(glm::angleAxis(0.5, glm::dvec3(0, 1, 0)))});
  EXPECT_TRUE(test::RotationNear(out[0], FromGlm(glm::angleAxis(0.5, glm::dvec3(0, 0, 1))), 1e-6));
  // Positions: 1 m up in centimetres becomes 1 m up in metres (with a fixed, unit-only root scale).
  RetargetOptions units;
  units.root_scale = 0.01;
  Vec3 root(0.0f);
  RunRetarget(BuildRetarget(source, target, JointMap{{0}, "one"}, units).value(), std::vector<Quat>{kIdentityQuat}, Vec3(0, 100, 0), &root);
  EXPECT_NEAR(root.z, 1.0f, 1e-6);
  EXPECT_NEAR(root.x, 0.0f, 1e-6);
}

TEST(RigBuilder, CoverageReportsChainsUnmappedAndUnused) {
  SkeletonBuilder s("cmu-like");
  s.Add("Hips", "", Vec3(0));
  s.Add("LowerBack", "Hips", Vec3(0, 1, 0));
  s.Add("Spine", "LowerBack", Vec3(0, 2, 0));
  s.Add("Finger", "Spine", Vec3(0, 1, 0));
  SkeletonBuilder t("game");
  t.Add("pelvis", "", Vec3(0));
  t.Add("spine", "pelvis", Vec3(0, 2, 0));
  t.Add("spine_twist", "spine", Vec3(0, 0.5f, 0));
  const Skeleton source = std::move(s.Build().value()), target = std::move(t.Build().value());
  const Retarget rig = BuildRetarget(source, target, JointMap{{0, 2, -1}, "by hand"}).value();
  const Coverage& c = rig.coverage;
  EXPECT_EQ(c.mapped.size(), 2u);
  ASSERT_EQ(c.chains.size(), 1u);
  EXPECT_EQ(c.chains[0].first, "spine");
  EXPECT_EQ(c.chains[0].second, (std::vector<std::string>{"LowerBack", "Spine"}));
  EXPECT_EQ(c.unmapped_targets, std::vector<std::string>{"spine_twist"});
  EXPECT_EQ(c.unused_sources, std::vector<std::string>{"Finger"});
  EXPECT_NE(c.Format().find("spine <- LowerBack * Spine"), std::string::npos) << c.Format();
  EXPECT_EQ(c.Summary(), "mapped 2/3 target joints, 1 unmapped, 1 of 4 source joints unused, 1 chains");
}

TEST(RigBuilder, RejectsMapsThatCrossTheHierarchy) {
  SkeletonBuilder s("source");
  s.Add("Hips", "", Vec3(0));
  s.Add("LeftLeg", "Hips", Vec3(1, -1, 0));
  s.Add("RightLeg", "Hips", Vec3(-1, -1, 0));
  SkeletonBuilder t("target");
  t.Add("pelvis", "", Vec3(0));
  t.Add("thigh_l", "pelvis", Vec3(1, -1, 0));
  t.Add("calf_l", "thigh_l", Vec3(0, -1, 0));
  const Skeleton source = std::move(s.Build().value()), target = std::move(t.Build().value());
  // calf_l -> RightLeg while its mapped parent thigh_l -> LeftLeg: not an ancestor.
  const Result<Retarget> rig = BuildRetarget(source, target, JointMap{{0, 1, 2}, "bad"});
  ASSERT_FALSE(rig.ok());
  EXPECT_NE(rig.message().find("'calf_l'"), std::string::npos) << rig.message();
  EXPECT_NE(rig.message().find("'thigh_l'"), std::string::npos) << rig.message();
  EXPECT_NE(rig.message().find("'RightLeg'"), std::string::npos) << rig.message();
}

TEST(RigBuilder, RejectsMapsOfTheWrongSizeOrRange) {
  SkeletonBuilder s("source");
  s.Add("Hips", "", Vec3(0));
  const Skeleton source = std::move(s.Build().value());
  const Result<Retarget> small = BuildRetarget(source, source, JointMap{{}, ""});
  ASSERT_FALSE(small.ok());
  EXPECT_NE(small.message().find("1 joints"), std::string::npos) << small.message();
  const Result<Retarget> range = BuildRetarget(source, source, JointMap{{3}, ""});
  ASSERT_FALSE(range.ok());
  EXPECT_NE(range.message().find("'Hips'"), std::string::npos) << range.message();
}

}  // namespace
}  // namespace animera
