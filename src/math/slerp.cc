// SPDX-License-Identifier: MIT
// Slerp with a normalised-lerp fallback for rotations nearly the same (slerp.h).
#include "math/slerp.h"

#include <cmath>

namespace animera {

glm::dquat Slerp(const glm::dquat& a, const glm::dquat& b, double u) {
  // q and -q are the same rotation: take the one on a's hemisphere, so the arc is the shorter one.
  const double dot = glm::dot(a, b);
  const glm::dquat near = dot < 0 ? -b : b;
  if (std::abs(dot) > kSlerpLerpAbove) return glm::normalize(a * (1.0 - u) + near * u);
  // The angle between the two 4-vectors from the chords to `near` and to `-near`: acos of the dot
  // product would lose half its digits as the dot product nears 1.
  const double theta = 2.0 * std::atan2(glm::length(near - a), glm::length(near + a));
  const double sine = std::sin(theta);
  return glm::normalize(a * (std::sin((1.0 - u) * theta) / sine) + near * (std::sin(u * theta) / sine));
}

Quat Slerp(const Quat& a, const Quat& b, double u) {
  return FromGlm(Slerp(glm::normalize(ToGlmD(a)), glm::normalize(ToGlmD(b)), u));
}

}  // namespace animera
