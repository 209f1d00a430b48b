// SPDX-License-Identifier: MIT
//
// The shortest rotation taking one direction onto another: the retarget builder's rest alignment
// (rig/) and the contacts pass's IK (contacts/) both turn bones with it.
#pragma once

#include <glm/gtc/quaternion.hpp>

namespace animera {

// The shortest rotation taking direction `from` onto direction `to` (neither need be unit). Opposite
// directions: half a turn about an axis perpendicular to `from`.
glm::dquat SwingBetween(glm::dvec3 from, glm::dvec3 to);
glm::quat SwingBetween(glm::vec3 from, glm::vec3 to);

}  // namespace animera
