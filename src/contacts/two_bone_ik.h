// SPDX-License-Identifier: MIT
//
// Analytic two-bone IK for a leg (hip, knee, ankle): the ankle is put on a goal with the knee in the
// plane through the hip, the goal and the knee as forward kinematics left it, on the knee's side of the
// hip-goal line. A goal out of reach is clamped smoothly: the reach approaches full extension without
// ever reaching it, so the knee never snaps straight. All positions and rotations are world ones.
#pragma once

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

namespace animera::contacts {

// The leg as forward kinematics left it.
struct LegChain {
  glm::vec3 hip{0.0f}, knee{0.0f}, ankle{0.0f};
  glm::quat upper_world{1, 0, 0, 0};  // world rotations of the upper leg (hip) and lower leg (knee) joints
  glm::quat lower_world{1, 0, 0, 0};
  // Where the knee bends when the leg is straight and its own plane is undefined (usually forward).
  glm::vec3 bend{0.0f, 0.0f, 1.0f};
};

struct LegSolution {
  glm::vec3 knee{0.0f}, ankle{0.0f};
  glm::quat upper_world{1, 0, 0, 0}, lower_world{1, 0, 0, 0};
};

// The distance the ankle is put at for a goal `distance` away from the hip, with full extension
// `full_reach`: the distance itself below (1 - soft) * full_reach, then an exponential approach to
// full_reach, continuous in value and slope. soft in (0, 1); 0 is a hard clamp.
float SoftReach(float distance, float full_reach, float soft);

// Reaches `goal` with `leg`; each joint turns by the shortest rotation that moves its bone where the
// solution puts it, so the thigh keeps its twist. `soft` as in SoftReach.
LegSolution SolveTwoBoneIk(const LegChain& leg, glm::vec3 goal, float soft);

}  // namespace animera::contacts
