// SPDX-License-Identifier: MIT
#include "timing/rotation_motion.h"

#include <algorithm>
#include <cmath>

namespace animera::timing {
namespace {

// The step from a to b as an axis and an angle in [0, pi], b = exp(angle axis / 2) a.
struct Step {
  glm::dvec3 axis{0.0};
  double angle = 0.0;
};

Step StepBetween(const glm::dquat& a, const glm::dquat& b) {
  glm::dquat d = b * glm::conjugate(a);
  if (d.w < 0) d = -d;  // the short way
  const double s = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
  Step step;
  if (s < 1e-300) return step;
  step.axis = glm::dvec3(d.x, d.y, d.z) / s;
  step.angle = 2.0 * std::atan2(s, d.w);
  return step;
}

glm::dquat Turn(const Step& step, double angle) {
  const double h = 0.5 * angle;
  const glm::dvec3 v = step.axis * std::sin(h);
  return glm::dquat(std::cos(h), v.x, v.y, v.z);
}

}  // namespace

Quat Continue(const Quat& a, const Quat& b, double s, double max_angle) {
  const glm::dquat qa = glm::normalize(ToGlmD(a)), qb = glm::normalize(ToGlmD(b));
  const Step step = StepBetween(qa, qb);
  const double angle = std::clamp(s * step.angle, -max_angle, max_angle);
  return FromGlm(glm::normalize(Turn(step, angle) * qb));
}

}  // namespace animera::timing
