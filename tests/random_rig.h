// SPDX-License-Identifier: MIT
//
// Random skeleton pairs for property tests: a random source tree with random joint axes, and a target
// derived from it the way real characters differ: different names, rest rotations and bone lengths,
// source joints skipped (so chains form), extra and unmapped target joints, an extra root above the
// hips, and target joints sharing one source joint.
#pragma once

#include <random>
#include <vector>

#include "math/quat.h"
#include "rig/joint_map.h"
#include "rig/skeleton.h"

namespace animera::test {

struct RandomRigOptions {
  size_t min_joints = 1;
  size_t max_joints = 40;
  bool random_source_axes = true;  // false: identity rest rotations, as in BVH
  bool random_target_axes = true;
  double skip_source = 0.2;        // probability a source joint has no target counterpart
  double unmapped_target = 0.1;    // probability a target counterpart is left unmapped
  double extra_target = 0.15;      // probability of an extra, unmapped target joint above a joint
  double shared_source = 0.05;     // probability of a second target joint on the same source joint
  double extra_root = 0.3;         // probability of an unmapped target root above everything
  // false: source joints no target joint reads have no offset (they sit on their parent, as CMU's
  // LeftFingerBase does), so each source bone between mapped joints is rigid in one joint's frame.
  bool unread_source_length = true;
};

struct RandomRig {
  Skeleton source;
  Skeleton target;
  JointMap map;
};

RandomRig MakeRandomRig(std::mt19937& rng, const RandomRigOptions& options = {});
glm::dquat RandomRotation(std::mt19937& rng);
Skeleton RandomSkeleton(std::mt19937& rng, size_t joints, bool random_axes, const std::string& prefix);
std::vector<Quat> RandomPose(std::mt19937& rng, size_t joints);

}  // namespace animera::test
