// SPDX-License-Identifier: MIT
//
// The rig table against the world-space oracle on random skeleton pairs.
#include <random>

#include <gtest/gtest.h>

#include "kernel/isa.h"
#include "kernel/retarget_job.h"
#include "oracle.h"
#include "random_rig.h"
#include "rig/retarget_builder.h"
#include "test_support.h"

namespace animera {
namespace {

using test::OracleRig;

OracleRig MakeOracle(const test::RandomRig& r, const Retarget& rig, bool use_rig_rest) {
  OracleRig o;
  o.source = &r.source;
  o.target = &r.target;
  o.source_of_target = r.map.source_of_target;
  for (size_t j = 0; j < r.target.size(); ++j) {
    o.target_rest_local.push_back(use_rig_rest ? ToGlmD(rig.target_rest_local[j]) : ToGlmD(r.target[j].rest_rotation));
  }
  o.conversion = rig.conversion;
  o.root_scale = rig.root_scale;
  return o;
}

std::vector<Quat> RunRetarget(const Retarget& rig, std::span<const Quat> source, Vec3 root_in = Vec3(0), Vec3* root_out = nullptr) {
  std::vector<Quat> target(rig.table.target_joint_count);
  RetargetJob job{&rig.table, source, root_in, target, root_out};
  EXPECT_TRUE(job.Run());
  return target;
}

// A random axis convention, so conversions include up-axis changes, mirrors and unit changes.
AxisConvention RandomAxes(std::mt19937& rng) {
  const char* names[] = {"bvh", "unity", "unreal", "blender", "up=x,forward=-z,hand=left,unit=mm"};
  return ParseAxisConvention(names[std::uniform_int_distribution<int>(0, 4)(rng)]).value();
}

constexpr double kTolerance = 1e-5;  // radians

// The table against the oracle in three random poses, joint by joint.
void ExpectOracleOnRandomPoses(const Retarget& rig, const OracleRig& oracle, const test::RandomRig& r, std::mt19937& rng,
                               size_t& compared) {
  for (int pose = 0; pose < 3; ++pose) {
    const std::vector<Quat> source = test::RandomPose(rng, r.source.size());
    const std::vector<Quat> got = RunRetarget(rig, source);
    const std::vector<glm::dquat> want = test::OracleRetarget(oracle, source);
    for (size_t j = 0; j < got.size(); ++j) {
      ASSERT_TRUE(test::RotationNear(ToGlmD(got[j]), want[j], kTolerance))
          << "pose " << pose << " target joint " << r.target[j].name << " of " << got.size() << " (maps to "
          << oracle.source_of_target[j] << ")";
      ++compared;
    }
  }
}

TEST(Oracle, RetargetTableMatchesWorldSpaceRetargetOnRandomRigs) {
  std::mt19937 rng(20261212);
  const std::vector<Isa> isas = SupportedIsas();
  size_t compared = 0, chains = 0, unmapped = 0;
  for (int trial = 0; trial < 1200; ++trial) {
    const test::RandomRig r = test::MakeRandomRig(rng);
    RetargetOptions options;
    options.align_rest_pose = trial % 2 == 1;
    options.isa = isas[trial % isas.size()];  // every backend this machine has meets the oracle
    if (trial % 3 == 0) options.source_axes = RandomAxes(rng), options.target_axes = RandomAxes(rng);
    const Result<Retarget> rig = BuildRetarget(r.source, r.target, r.map, options);
    ASSERT_TRUE(rig.ok()) << rig.message();
    chains += rig->coverage.chains.size();
    unmapped += rig->coverage.unmapped_targets.size();
    const OracleRig oracle = MakeOracle(r, *rig, options.align_rest_pose);
    ASSERT_NO_FATAL_FAILURE(ExpectOracleOnRandomPoses(*rig, oracle, r, rng, compared)) << "trial " << trial;
  }
  // The random rigs must actually exercise chains and unmapped joints, or the test proves less than it says.
  EXPECT_GT(chains, 500u);
  EXPECT_GT(unmapped, 500u);
  EXPECT_GT(compared, 50000u);
}

// Where a mapped joint's one mapped child sits below skipped source joints of which exactly one adds
// length, the source bone is rigid in the frame of that joint's parent: the world-space retarget of a map
// that gives the mapped joint that source joint instead. Worked out here from offsets alone.
std::vector<int> RigidBoneMap(const Skeleton& source, const Skeleton& target, const std::vector<int>& m) {
  std::vector<int> out = m;
  for (size_t j = 0; j < target.size(); ++j) {
    if (m[j] < 0) continue;
    std::vector<size_t> below;  // mapped joints whose nearest mapped ancestor is j
    for (size_t c = j + 1; c < target.size(); ++c) {
      int a = target[c].parent;
      while (a != kNoParent && m[a] < 0) a = target[a].parent;
      if (m[c] >= 0 && a == static_cast<int>(j)) below.push_back(c);
    }
    if (below.size() != 1 || m[below[0]] == m[j]) continue;
    int with_length = 0, parent_of_it = m[j];
    for (int s = m[below[0]]; s != m[j]; s = source[s].parent) {
      if (source[s].offset != Vec3(0.0f)) ++with_length, parent_of_it = source[s].parent;
    }
    if (with_length == 1) out[j] = parent_of_it;
  }
  return out;
}

TEST(Oracle, ARigidBoneTurnsAsTheWorldSpaceRetargetOfItsLastSkippedJoint) {
  std::mt19937 rng(20261224);
  test::RandomRigOptions rigid;
  rigid.unread_source_length = false;  // skipped joints sit on their parents
  rigid.shared_source = 0;             // no second target joint on one source joint
  size_t moved = 0, compared = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const test::RandomRig r = test::MakeRandomRig(rng, rigid);
    RetargetOptions options;
    options.align_rest_pose = trial % 2 == 1;
    if (trial % 3 == 0) options.source_axes = RandomAxes(rng), options.target_axes = RandomAxes(rng);
    const Result<Retarget> rig = BuildRetarget(r.source, r.target, r.map, options);
    ASSERT_TRUE(rig.ok()) << rig.message();
    OracleRig oracle = MakeOracle(r, *rig, options.align_rest_pose);
    oracle.source_of_target = RigidBoneMap(r.source, r.target, r.map.source_of_target);
    for (size_t j = 0; j < r.target.size(); ++j) moved += oracle.source_of_target[j] != r.map.source_of_target[j];
    ASSERT_NO_FATAL_FAILURE(ExpectOracleOnRandomPoses(*rig, oracle, r, rng, compared)) << "trial " << trial;
  }
  EXPECT_GT(moved, 300u);  // the rigid bones must be there, or the test proves less than it says
  EXPECT_GT(compared, 20000u);
}

TEST(Oracle, RestPoseInGivesRestPoseOutWithoutAlignment) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 300; ++trial) {
    const test::RandomRig r = test::MakeRandomRig(rng);
    RetargetOptions options;
    options.align_rest_pose = false;
    const Result<Retarget> rig = BuildRetarget(r.source, r.target, r.map, options);
    ASSERT_TRUE(rig.ok()) << rig.message();
    std::vector<Quat> rest;
    for (const Joint& j : r.source.joints()) rest.push_back(j.rest_rotation);
    const std::vector<Quat> got = RunRetarget(*rig, rest);
    for (size_t j = 0; j < got.size(); ++j) {
      ASSERT_TRUE(test::RotationNear(got[j], r.target[j].rest_rotation, 1e-6)) << "trial " << trial << " joint " << j;
    }
  }
}

TEST(Oracle, RestPoseInGivesAlignedRestPoseOut) {
  std::mt19937 rng(8);
  for (int trial = 0; trial < 300; ++trial) {
    const test::RandomRig r = test::MakeRandomRig(rng);
    const Result<Retarget> rig = BuildRetarget(r.source, r.target, r.map);
    ASSERT_TRUE(rig.ok()) << rig.message();
    std::vector<Quat> rest;
    for (const Joint& j : r.source.joints()) rest.push_back(j.rest_rotation);
    const std::vector<Quat> got = RunRetarget(*rig, rest);
    for (size_t j = 0; j < got.size(); ++j) {
      ASSERT_TRUE(test::RotationNear(got[j], rig->target_rest_local[j], 1e-6)) << "trial " << trial << " joint " << j;
    }
  }
}

// The deepest joint that is `joints`' ancestor or one of them (-1 when they share none), by trying
// every joint: the rule written plainly, not as the builder walks it.
int DeepestCommonAncestor(const Skeleton& s, const std::vector<int>& joints) {
  int best = -1, best_depth = -1;
  for (size_t a = 0; a < s.size(); ++a) {
    bool above_all = !joints.empty();
    for (const int j : joints) above_all = above_all && s.IsAncestorOrSelf(static_cast<int>(a), j);
    int depth = 0;
    for (int p = s[a].parent; p != kNoParent; p = s[p].parent) ++depth;
    if (above_all && depth > best_depth) best = static_cast<int>(a), best_depth = depth;
  }
  return best;
}

TEST(Oracle, RootTranslationFollowsSourceHips) {
  std::mt19937 rng(9);
  size_t checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const test::RandomRig r = test::MakeRandomRig(rng);
    RetargetOptions options;
    if (trial % 2 == 0) options.source_axes = RandomAxes(rng), options.target_axes = RandomAxes(rng);
    const Result<Retarget> rig = BuildRetarget(r.source, r.target, r.map, options);
    ASSERT_TRUE(rig.ok()) << rig.message();
    // The root motion's joint: the lowest above every mapped target joint; the source's, the joint it
    // reads or else the lowest above every source joint the map reads.
    std::vector<int> targets, sources;
    for (size_t j = 0; j < r.target.size(); ++j) {
      if (r.map.source_of_target[j] >= 0) targets.push_back(static_cast<int>(j)), sources.push_back(r.map.source_of_target[j]);
    }
    const int joint = DeepestCommonAncestor(r.target, targets);
    ASSERT_EQ(rig->table.root.target_joint, joint) << "trial " << trial;
    if (joint < 0) continue;
    const int hips = r.map.source_of_target[joint] >= 0 ? r.map.source_of_target[joint] : DeepestCommonAncestor(r.source, sources);
    ASSERT_EQ(rig->root_source, hips) << "trial " << trial;
    const std::vector<Quat> source = test::RandomPose(rng, r.source.size());
    const Vec3 root_in(3.0f, -40.0f, 12.5f);
    Vec3 root_out(0.0f);
    RunRetarget(*rig, source, root_in, &root_out);
    const glm::dvec3 want = test::OracleRootTranslation(MakeOracle(r, *rig, true), source, root_in,
                                                        hips, joint);
    ASSERT_NEAR(root_out.x, want.x, 1e-3 * (1 + std::abs(want.x))) << "trial " << trial;
    ASSERT_NEAR(root_out.y, want.y, 1e-3 * (1 + std::abs(want.y))) << "trial " << trial;
    ASSERT_NEAR(root_out.z, want.z, 1e-3 * (1 + std::abs(want.z))) << "trial " << trial;
    ++checked;
  }
  EXPECT_GT(checked, 200u);
}

}  // namespace
}  // namespace animera
