// SPDX-License-Identifier: MIT
//
// For the timing tests (timing_*_test.cc): the analytic motion they are checked against (each joint
// turning at a known angular velocity from a random start), its worst error, and timed frames.
#pragma once

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "timing/delivery.h"
#include "timing/rotation_motion.h"

namespace animera::timing::harness {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kFloatTolerance = 2e-6;  // radians: a few float roundings of a unit quaternion
inline constexpr int64_t kPeriod = 8'333'333;     // 120 fps

// The oracle: rotation about a unit axis by an angle, in double, written out from the definition.
inline glm::dquat AxisAngle(glm::dvec3 axis, double angle) {
  axis = glm::normalize(axis);
  return glm::dquat(std::cos(angle / 2), axis.x * std::sin(angle / 2), axis.y * std::sin(angle / 2), axis.z * std::sin(angle / 2));
}

// Joint j turns about axis_j at omega_j rad/s from rest rotation start_j: q_j(t) = exp(t w / 2) start_j.
struct SteadyMotion {
  std::vector<glm::dvec3> axes;
  std::vector<double> omega;
  std::vector<glm::dquat> start;
  glm::dvec3 root_start{1, 2, 3}, root_velocity{30, -10, 5};  // units per second

  static SteadyMotion Random(size_t joints, uint32_t seed, double max_omega = 6.0) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n;
    std::uniform_real_distribution<double> u(-max_omega, max_omega);
    SteadyMotion m;
    for (size_t j = 0; j < joints; ++j) {
      m.axes.push_back(glm::normalize(glm::dvec3(n(rng), n(rng), n(rng))));
      m.omega.push_back(u(rng));
      m.start.push_back(glm::normalize(glm::dquat(n(rng), n(rng), n(rng), n(rng))));
    }
    return m;
  }
  Quat At(size_t j, double seconds) const { return FromGlm(AxisAngle(axes[j], omega[j] * seconds) * start[j]); }
  Vec3 RootAt(double seconds) const { return Vec3(root_start + root_velocity * seconds); }
  std::vector<Quat> Pose(double seconds) const {
    std::vector<Quat> pose;
    for (size_t j = 0; j < axes.size(); ++j) pose.push_back(At(j, seconds));
    return pose;
  }
};

inline double Seconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

inline TimedFrame Frame(uint64_t sequence, int64_t capture, int64_t receive, const std::vector<Quat>& pose, Vec3 root,
                        uint64_t session = 7) {
  return TimedFrame{session, sequence, capture, receive, pose, root};
}

// The worst joint's angle between a sample and the motion at `seconds`.
inline double WorstError(const SteadyMotion& m, const std::vector<Quat>& got, double seconds) {
  double worst = 0;
  for (size_t j = 0; j < got.size(); ++j) worst = std::max(worst, Angle(got[j], m.At(j, seconds)));
  return worst;
}

}  // namespace animera::timing::harness
