// SPDX-License-Identifier: MIT
//
// The one Slerp (math/slerp.h) against rotations written out from their axis and angle: halfway and a
// quarter of the way by hand, the shorter arc, constant angular velocity over random pairs, and the
// normalised-lerp fallback for rotations nearly the same.
#include "math/slerp.h"

#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "test_support.h"

namespace animera {
namespace {

using test::RotationNear;

constexpr double kPi = std::numbers::pi;

// A rotation about a unit axis by an angle, from the definition (w first, as glm::dquat takes it).
glm::dquat AxisAngle(glm::dvec3 axis, double angle) {
  axis = glm::normalize(axis);
  const double s = std::sin(angle / 2);
  return glm::dquat(std::cos(angle / 2), axis.x * s, axis.y * s, axis.z * s);
}

TEST(Slerp, QuarterAndHalfOfARightAngleAboutOneAxis) {
  const glm::dquat a(1, 0, 0, 0), b = AxisAngle({0, 0, 1}, kPi / 2);
  EXPECT_TRUE(RotationNear(Slerp(a, b, 0.0), a, 1e-15));
  EXPECT_TRUE(RotationNear(Slerp(a, b, 1.0), b, 1e-15));
  // 45 degrees about Z is (cos 22.5, 0, 0, sin 22.5) = (0.92388, 0, 0, 0.38268).
  const glm::dquat half = Slerp(a, b, 0.5);
  EXPECT_NEAR(half.w, 0.9238795325112867, 1e-15);
  EXPECT_NEAR(half.x, 0.0, 1e-15);
  EXPECT_NEAR(half.y, 0.0, 1e-15);
  EXPECT_NEAR(half.z, 0.3826834323650898, 1e-15);
  EXPECT_TRUE(RotationNear(Slerp(a, b, 0.25), AxisAngle({0, 0, 1}, kPi / 8), 1e-15));
}

TEST(Slerp, TakesTheShorterArc) {
  // 350 degrees about X is -10 degrees: halfway is -5 degrees, not 175, and -b gives the same.
  const glm::dquat a(1, 0, 0, 0), b = AxisAngle({1, 0, 0}, 350 * kPi / 180);
  ASSERT_LT(b.w, 0.0);
  for (const double u : {0.25, 0.5, 0.75}) {
    const glm::dquat want = AxisAngle({1, 0, 0}, -10 * u * kPi / 180);
    EXPECT_TRUE(RotationNear(Slerp(a, b, u), want, 1e-14)) << u;
    EXPECT_TRUE(RotationNear(Slerp(a, -b, u), want, 1e-14)) << u;
  }
}

TEST(Slerp, TurnsAtConstantAngularVelocity) {
  // Between random pairs from 0.01 rad to a half turn apart (the sine formula, not the lerp below it):
  // the result is the start turned by u of the step.
  std::mt19937 rng(7);
  std::normal_distribution<double> n;
  std::uniform_real_distribution<double> angle(0.01, kPi);
  for (int i = 0; i < 200; ++i) {
    const glm::dvec3 axis(n(rng), n(rng), n(rng));
    const glm::dquat a = glm::normalize(glm::dquat(n(rng), n(rng), n(rng), n(rng)));
    const double step = angle(rng);
    const glm::dquat b = AxisAngle(axis, step) * a;
    for (const double u : {0.0, 0.1, 1.0 / 3.0, 0.5, 0.9, 1.0}) {
      const glm::dquat q = Slerp(a, b, u);
      EXPECT_NEAR(glm::length(q), 1.0, 1e-15);
      EXPECT_TRUE(RotationNear(q, AxisAngle(axis, u * step) * a, 1e-12)) << "pair " << i << " u " << u;
    }
  }
}

TEST(Slerp, RotationsNearlyTheSameAreLerpedAndStayOnTheArc) {
  // Either side of the fallback (dot 0.9999995: rotations 2e-3 rad apart), down to none at all.
  const glm::dquat a = glm::normalize(glm::dquat(0.3, -0.5, 0.7, 0.4));
  const double threshold = 2 * std::acos(kSlerpLerpAbove);  // the rotation angle whose half has that cosine
  ASSERT_NEAR(threshold, 2e-3, 1e-6);
  for (const double step : {0.0, 1e-12, 1e-7, 1e-4, 0.999 * threshold, 1.001 * threshold, 1e-2}) {
    const glm::dquat b = AxisAngle({1, 2, -1}, step) * a;
    for (const double u : {0.0, 0.2, 0.5, 0.8, 1.0}) {
      const glm::dquat q = Slerp(a, b, u);
      ASSERT_TRUE(std::isfinite(q.w) && std::isfinite(q.x)) << step;
      EXPECT_NEAR(glm::length(q), 1.0, 1e-15) << step;
      EXPECT_TRUE(RotationNear(q, AxisAngle({1, 2, -1}, u * step) * a, 1e-10)) << "step " << step << " u " << u;
    }
  }
}

TEST(Slerp, FloatRotationsAreNormalisedAndRoundedOnce) {
  const Quat a{0, 0, 0, 2};  // identity, twice too long
  const Quat b = FromGlm(AxisAngle({0, 1, 0}, kPi / 2));
  const Quat q = Slerp(a, b, 0.5);
  EXPECT_NEAR(Norm(q), 1.0f, 1e-7f);
  EXPECT_TRUE(RotationNear(q, FromGlm(AxisAngle({0, 1, 0}, kPi / 4)), 1e-7));
  // Rounded once: the float result is the double one rounded.
  const glm::dquat exact = Slerp(glm::dquat(1, 0, 0, 0), glm::normalize(ToGlmD(b)), 0.5);
  EXPECT_EQ(q, FromGlm(exact));
}

}  // namespace
}  // namespace animera
