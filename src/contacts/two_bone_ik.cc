// SPDX-License-Identifier: MIT
#include "contacts/two_bone_ik.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "math/swing.h"

namespace animera::contacts {

float SoftReach(float distance, float full_reach, float soft) {
  const float knee = (1.0f - soft) * full_reach;
  if (distance <= knee || soft <= 0.0f) return std::min(distance, full_reach);
  // Slope 1 where it starts, full_reach approached as distance grows.
  const float band = full_reach - knee;
  return knee + band * (1.0f - std::exp(-(distance - knee) / band));
}

namespace {

// The unit part of `v` perpendicular to unit `e`, or zero when there is (almost) none.
glm::vec3 Perpendicular(glm::vec3 v, glm::vec3 e, float scale) {
  const glm::vec3 p = v - e * glm::dot(e, v);
  const float length = glm::length(p);
  return length > 1e-5f * scale ? p / length : glm::vec3(0.0f);
}

}  // namespace

LegSolution SolveTwoBoneIk(const LegChain& leg, glm::vec3 goal, float soft) {
  const float upper = glm::length(leg.knee - leg.hip);
  const float lower = glm::length(leg.ankle - leg.knee);
  const float full = upper + lower;
  const glm::vec3 to_goal = goal - leg.hip;
  const float distance = glm::length(to_goal);
  const glm::vec3 e = distance > 1e-6f * full ? to_goal / distance : glm::normalize(leg.ankle - leg.hip);
  // Folded shut is as unreachable as fully straight; that end is clamped hard (a leg never gets there).
  const float reach = std::max(SoftReach(distance, full, soft), std::abs(upper - lower) + 1e-4f * full);

  // The knee's side: the FK knee, else the bend direction, else any perpendicular.
  glm::vec3 u = Perpendicular(leg.knee - leg.hip, e, full);
  if (u == glm::vec3(0.0f)) u = Perpendicular(leg.bend, e, 1.0f);
  if (u == glm::vec3(0.0f)) u = Perpendicular(glm::vec3(1, 0, 0), e, 1.0f);
  if (u == glm::vec3(0.0f)) u = Perpendicular(glm::vec3(0, 1, 0), e, 1.0f);

  // Law of cosines at the hip for the angle between the thigh and the hip-ankle line.
  const float cos_hip = std::clamp((upper * upper + reach * reach - lower * lower) / (2.0f * upper * reach), -1.0f, 1.0f);
  const float sin_hip = std::sqrt(std::max(0.0f, 1.0f - cos_hip * cos_hip));
  LegSolution out;
  out.knee = leg.hip + upper * (cos_hip * e + sin_hip * u);
  out.ankle = leg.hip + reach * e;
  const glm::quat thigh = SwingBetween(leg.knee - leg.hip, out.knee - leg.hip);
  const glm::quat shin = SwingBetween(thigh * (leg.ankle - leg.knee), out.ankle - out.knee);
  out.upper_world = glm::normalize(thigh * leg.upper_world);
  out.lower_world = glm::normalize(shin * thigh * leg.lower_world);
  return out;
}

}  // namespace animera::contacts
