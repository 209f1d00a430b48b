// SPDX-License-Identifier: MIT
//
// The oracle: a slow, obviously-correct world-space retarget, in double-precision matrices, sharing no
// code with the rig builder or the kernel. Per frame: source forward kinematics; per source joint the
// world rotation delta from its rest pose; each mapped target joint's rest world rotation turned by its
// source's delta (conjugated into target coordinates); unmapped target joints keep their rest local
// rotation; then back to locals.
#pragma once

#include <span>
#include <vector>

#include <glm/mat3x3.hpp>

#include "math/quat.h"
#include "rig/skeleton.h"

namespace animera::test {

struct OracleRig {
  const Skeleton* source = nullptr;
  const Skeleton* target = nullptr;
  std::vector<int> source_of_target;         // -1: unmapped
  std::vector<glm::dquat> target_rest_local;  // the target rest pose to retarget onto
  glm::dmat3 conversion{1.0};                 // source -> target coordinates (may mirror and scale)
  double root_scale = 1.0;
};

// Target local rotations for one frame of source local rotations.
std::vector<glm::dquat> OracleRetarget(const OracleRig& rig, std::span<const Quat> source_local);

// The local translation of target joint `joint` (whose ancestors are unmapped and stay at rest) when
// it follows the world position of source joint `source_joint`, scaled by rig.root_scale.
glm::dvec3 OracleRootTranslation(const OracleRig& rig, std::span<const Quat> source_local,
                                 const Vec3& source_root_translation, int source_joint, int joint);

// World rotations of every joint for given local rotations (double, matrices).
std::vector<glm::dmat3> WorldRotations(const Skeleton& skeleton, std::span<const glm::dquat> local);
// World positions of every joint for given local rotations and root translation.
std::vector<glm::dvec3> WorldPositions(const Skeleton& skeleton, std::span<const glm::dquat> local,
                                       const glm::dvec3& root_translation);

std::vector<glm::dquat> ToDouble(std::span<const Quat> q);

}  // namespace animera::test
