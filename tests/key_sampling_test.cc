// SPDX-License-Identifier: MIT
//
// The key sampler every keyed format uses (io/key_sampling.h), on tracks small enough to check by hand:
// between two keys, before the first and after the last, step, glTF's cubic spline, and rotations.
#include "io/key_sampling.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "test_support.h"

namespace animera {
namespace {

using test::RotationNear;

constexpr double kPi = std::numbers::pi;

KeyTrack Vectors(std::vector<double> times, std::vector<double> values,
                 KeyInterpolation interpolation = KeyInterpolation::kLinear) {
  return KeyTrack{std::move(times), std::move(values), 3, interpolation};
}

// A rotation about a unit axis, stored as a track stores it: x y z w.
std::vector<double> AboutAxis(glm::dvec3 axis, double angle) {
  axis = glm::normalize(axis);
  const double s = std::sin(angle / 2);
  return {axis.x * s, axis.y * s, axis.z * s, std::cos(angle / 2)};
}

glm::dquat Rotation(const std::vector<double>& xyzw) { return glm::dquat(xyzw[3], xyzw[0], xyzw[1], xyzw[2]); }

void ExpectVector(const glm::dvec3& got, const glm::dvec3& want) {
  EXPECT_NEAR(got.x, want.x, 1e-12);
  EXPECT_NEAR(got.y, want.y, 1e-12);
  EXPECT_NEAR(got.z, want.z, 1e-12);
}

TEST(KeySampling, LinearBetweenTwoKeysMovesInProportionToTime) {
  const KeyTrack track = Vectors({1.0, 3.0}, {0, 0, 0, 4, 8, -2});
  ExpectVector(SampleVector(track, 1.5), {1, 2, -0.5});
  ExpectVector(SampleVector(track, 2.0), {2, 4, -1});
  ExpectVector(SampleVector(track, 1.0), {0, 0, 0});
  ExpectVector(SampleVector(track, 3.0), {4, 8, -2});
}

TEST(KeySampling, HeldBeforeTheFirstKeyAndAfterTheLast) {
  const KeyTrack track = Vectors({1.0, 2.0, 4.0}, {1, 1, 1, 2, 2, 2, 5, 6, 7});
  ExpectVector(SampleVector(track, -10.0), {1, 1, 1});
  ExpectVector(SampleVector(track, 0.999), {1, 1, 1});
  ExpectVector(SampleVector(track, 4.001), {5, 6, 7});
  ExpectVector(SampleVector(track, 1e9), {5, 6, 7});
  ExpectVector(SampleVector(track, 3.0), {3.5, 4, 4.5});  // halfway in the second interval
  const KeyTrack one = Vectors({2.0}, {9, 8, 7});
  for (const double t : {0.0, 2.0, 5.0}) ExpectVector(SampleVector(one, t), {9, 8, 7});
}

TEST(KeySampling, StepHoldsTheLastKeyAtOrBeforeTheTime) {
  const KeyTrack track = Vectors({0.0, 1.0, 2.0}, {0, 0, 0, 10, 10, 10, 20, 20, 20}, KeyInterpolation::kStep);
  ExpectVector(SampleVector(track, 0.999), {0, 0, 0});
  ExpectVector(SampleVector(track, 1.0), {10, 10, 10});
  ExpectVector(SampleVector(track, 1.5), {10, 10, 10});
  ExpectVector(SampleVector(track, 2.5), {20, 20, 20});
  std::vector<double> quarter_turn = AboutAxis({0, 0, 1}, 0.0);
  for (const double v : AboutAxis({0, 0, 1}, kPi / 2)) quarter_turn.push_back(v);
  const KeyTrack turns{{0.0, 1.0}, quarter_turn, 4, KeyInterpolation::kStep};
  EXPECT_TRUE(RotationNear(SampleRotation(turns, 0.9), glm::dquat(1, 0, 0, 0), 1e-15));
  EXPECT_TRUE(RotationNear(SampleRotation(turns, 1.0), Rotation(AboutAxis({0, 0, 1}, kPi / 2)), 1e-15));
}

TEST(KeySampling, CubicSplineIsHermitesWithTangentsScaledByTheInterval) {
  // Keys at 0 and 2 s: in-tangent, value, out-tangent each. Value 0 leaving at 0.5/s, value 1 arriving
  // flat. At u = 1/2 the Hermite basis is h00 = 1/2, h10 = 1/8, h01 = 1/2, h11 = -1/8, and the tangents
  // are scaled by the 2 s interval: 1/2 * 0 + 1/8 * (2 * 0.5) + 1/2 * 1 - 1/8 * (2 * 0) = 0.625.
  const KeyTrack track = Vectors({0.0, 2.0},
                                 {0, 0, 0, 0, 0, 0, 0.5, 0, 0,   //
                                  0, 0, 0, 1, 2, 4, 9, 9, 9},  // the last out-tangent plays no part
                                 KeyInterpolation::kCubic);
  const glm::dvec3 mid = SampleVector(track, 1.0);
  EXPECT_NEAR(mid.x, 0.625, 1e-12);
  EXPECT_NEAR(mid.y, 1.0, 1e-12);  // no tangents: the plain cubic blend, (p0 + p1) / 2 at the middle
  EXPECT_NEAR(mid.z, 2.0, 1e-12);
  ExpectVector(SampleVector(track, 0.0), {0, 0, 0});
  ExpectVector(SampleVector(track, 2.0), {1, 2, 4});
  ExpectVector(SampleVector(track, 7.0), {1, 2, 4});  // held after the last key, tangents or not
}

TEST(KeySampling, RotationsSlerpBetweenKeysTheShorterWay) {
  // Identity, then a quarter turn about Y stored three times too long and on the far hemisphere.
  std::vector<double> values = AboutAxis({0, 1, 0}, 0.0);
  for (const double v : AboutAxis({0, 1, 0}, kPi / 2)) values.push_back(-3 * v);
  const KeyTrack track{{0.0, 1.0}, values, 4, KeyInterpolation::kLinear};
  for (const double t : {0.25, 0.5, 0.75}) {
    const glm::dquat q = SampleRotation(track, t);
    EXPECT_NEAR(glm::length(q), 1.0, 1e-15);
    EXPECT_TRUE(RotationNear(q, Rotation(AboutAxis({0, 1, 0}, t * kPi / 2)), 1e-14)) << t;
  }
  EXPECT_TRUE(RotationNear(SampleRotation(track, -1.0), glm::dquat(1, 0, 0, 0), 1e-15));
  EXPECT_TRUE(RotationNear(SampleRotation(track, 2.0), Rotation(AboutAxis({0, 1, 0}, kPi / 2)), 1e-15));
}

TEST(KeySampling, CubicRotationsAreNormalised) {
  // Flat tangents between identity and a quarter turn about Z: halfway the spline is the mean of the two
  // keys, which normalised is the eighth turn (the mean of two unit quaternions bisects them).
  std::vector<double> values(4, 0.0);
  for (const double v : AboutAxis({0, 0, 1}, 0.0)) values.push_back(v);
  values.insert(values.end(), 4, 0.0);
  values.insert(values.end(), 4, 0.0);
  for (const double v : AboutAxis({0, 0, 1}, kPi / 2)) values.push_back(v);
  values.insert(values.end(), 4, 0.0);
  const KeyTrack track{{0.0, 1.0}, values, 4, KeyInterpolation::kCubic};
  const glm::dquat q = SampleRotation(track, 0.5);
  EXPECT_NEAR(glm::length(q), 1.0, 1e-15);
  EXPECT_TRUE(RotationNear(q, Rotation(AboutAxis({0, 0, 1}, kPi / 4)), 1e-14));
}

}  // namespace
}  // namespace animera
