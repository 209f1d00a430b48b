// SPDX-License-Identifier: MIT
#include "protocols/rokoko/local_rotations.h"

#include <array>
#include <cassert>
#include <cmath>

#include "protocols/ingress.h"

namespace animera::rokoko {

DropReason LocalRotations(const Skeleton& skeleton, std::span<const Quat> world, uint64_t present, std::span<Quat> local) {
  constexpr size_t kMost = 64;
  assert(skeleton.size() <= kMost && world.size() >= skeleton.size() && local.size() == skeleton.size());
  std::array<glm::dquat, kMost> stand_in;  // every joint's world rotation, given or stood in for
  for (size_t j = 0; j < skeleton.size(); ++j) {
    const Joint& joint = skeleton[j];
    const glm::dquat parent = joint.parent == kNoParent ? glm::dquat(1, 0, 0, 0) : stand_in[joint.parent];
    if ((present >> j) & 1) {
      const Quat& w = world[j];
      if (!IsFinite(w)) return DropReason::kNonFinite;
      const glm::dquat q = ToGlmD(w);
      const double norm = glm::length(q);
      if (std::abs(norm - 1.0) > static_cast<double>(kNormTolerance)) return DropReason::kNotNormalized;
      stand_in[j] = q / norm;
    } else {
      stand_in[j] = parent * ToGlmD(joint.rest_rotation);
    }
    local[j] = FromGlm(glm::normalize(glm::conjugate(parent) * stand_in[j]));
  }
  return DropReason::kNone;
}

}  // namespace animera::rokoko
