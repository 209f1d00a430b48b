// SPDX-License-Identifier: MIT
#include "math/euler.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "test_support.h"

namespace animera {
namespace {

using test::RotationNear;

const std::vector<EulerOrder> kAllOrders = {{{0, 1, 2}}, {{0, 2, 1}}, {{1, 0, 2}},
                                            {{1, 2, 0}}, {{2, 0, 1}}, {{2, 1, 0}}};

constexpr double kDeg = kDegreesToRadians;

glm::dvec3 Rotate(const glm::dquat& q, const glm::dvec3& v) { return q * v; }

void ExpectVectorNear(const glm::dvec3& actual, const glm::dvec3& expected) {
  EXPECT_NEAR(actual.x, expected.x, 1e-12);
  EXPECT_NEAR(actual.y, expected.y, 1e-12);
  EXPECT_NEAR(actual.z, expected.z, 1e-12);
}

// A rotation matrix about one axis, written out from its definition rather than through quaternions.
glm::dmat3 AxisMatrix(int axis, double radians) {
  const double c = std::cos(radians), s = std::sin(radians);
  glm::dmat3 m(1.0);  // GLM is column major: m[column][row]
  const int a = (axis + 1) % 3, b = (axis + 2) % 3;
  m[a][a] = c;
  m[b][a] = -s;
  m[a][b] = s;
  m[b][b] = c;
  return m;
}

TEST(Euler, ParsesOrderNames) {
  EXPECT_EQ(ParseEulerOrder("ZXY"), kEulerZXY);
  EXPECT_EQ(ParseEulerOrder("zyx"), kEulerZYX);
  EXPECT_EQ(ParseEulerOrder("xYz"), (EulerOrder{{0, 1, 2}}));
  EXPECT_FALSE(ParseEulerOrder("ZZY"));
  EXPECT_FALSE(ParseEulerOrder("XY"));
  EXPECT_FALSE(ParseEulerOrder("XYZW"));
  EXPECT_FALSE(ParseEulerOrder("XYW"));
  EXPECT_FALSE(ParseEulerOrder(""));
  for (const EulerOrder& order : kAllOrders) EXPECT_EQ(ParseEulerOrder(ToString(order)), order);
  EXPECT_EQ(ToString(kEulerZXY), "ZXY");
}

// A single 90 degree turn about each axis, checked against where it must send the basis vectors.
TEST(Euler, NinetyDegreesAboutEachAxis) {
  const glm::dvec3 x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
  // ZXY with (90, 0, 0) is a Z turn: X goes to Y.
  ExpectVectorNear(Rotate(QuatFromEuler(kEulerZXY, {90 * kDeg, 0, 0}), x), y);
  // ZXY with (0, 90, 0) is an X turn: Y goes to Z.
  ExpectVectorNear(Rotate(QuatFromEuler(kEulerZXY, {0, 90 * kDeg, 0}), y), z);
  // ZXY with (0, 0, 90) is a Y turn: Z goes to X.
  ExpectVectorNear(Rotate(QuatFromEuler(kEulerZXY, {0, 0, 90 * kDeg}), z), x);
}

// The last-listed axis is applied first: ZXY (90, 90, 0) is Rz(90) * Rx(90), so Z goes to -Y under
// the X turn, then to X under the Z turn. The other product order would send Z to -Y.
TEST(Euler, LastListedAxisIsAppliedFirst) {
  const glm::dvec3 x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
  ExpectVectorNear(Rotate(QuatFromEuler(kEulerZXY, {90 * kDeg, 90 * kDeg, 0}), z), x);
  // XYZ (90, 90, 0) is Rx(90) * Ry(90): X goes to -Z under Y, then to Y under X.
  ExpectVectorNear(Rotate(QuatFromEuler(EulerOrder{{0, 1, 2}}, {90 * kDeg, 90 * kDeg, 0}), x), y);
}

// QuatFromEuler against a product of textbook axis matrices, R = R_first * R_second * R_third.
TEST(Euler, MatchesMatrixProduct) {
  const std::array<double, 3> angles{30 * kDeg, -50 * kDeg, 115 * kDeg};
  for (const EulerOrder& order : kAllOrders) {
    const glm::dmat3 expected = AxisMatrix(order.axes[0], angles[0]) * AxisMatrix(order.axes[1], angles[1]) *
                                AxisMatrix(order.axes[2], angles[2]);
    const glm::dmat3 actual = glm::mat3_cast(QuatFromEuler(order, angles));
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r < 3; ++r) EXPECT_NEAR(actual[c][r], expected[c][r], 1e-12) << ToString(order);
    }
  }
}

TEST(Euler, RecoversKnownAngles) {
  // Rz(30) * Rx(20) * Ry(10) built from GLM directly, read back as ZXY.
  const glm::dquat q = glm::angleAxis(30 * kDeg, glm::dvec3(0, 0, 1)) * glm::angleAxis(20 * kDeg, glm::dvec3(1, 0, 0)) *
                       glm::angleAxis(10 * kDeg, glm::dvec3(0, 1, 0));
  const std::array<double, 3> angles = EulerFromQuat(kEulerZXY, q);
  EXPECT_NEAR(angles[0], 30 * kDeg, 1e-12);
  EXPECT_NEAR(angles[1], 20 * kDeg, 1e-12);
  EXPECT_NEAR(angles[2], 10 * kDeg, 1e-12);
}

// Every order, over a grid that includes the range ends and the approach to gimbal lock: the angles
// come back when the middle one is away from +-90 degrees, and the rotation always does.
TEST(Euler, RoundTripsAllOrdersOverGrid) {
  const std::vector<double> outer = {-179, -135, -90, -45, -10, 0, 0.5, 30, 90, 120, 179};
  const std::vector<double> middle = {-90, -89.999, -89.9, -89, -60, -1, 0, 1, 45, 89, 89.9, 89.999, 90};
  for (const EulerOrder& order : kAllOrders) {
    for (double a : outer) {
      for (double b : middle) {
        for (double c : outer) {
          const std::array<double, 3> in{a * kDeg, b * kDeg, c * kDeg};
          const glm::dquat q = QuatFromEuler(order, in);
          const std::array<double, 3> out = EulerFromQuat(order, q);
          const std::string label = ToString(order) + " (" + std::to_string(a) + ", " + std::to_string(b) +
                                    ", " + std::to_string(c) + ")";
          EXPECT_TRUE(RotationNear(QuatFromEuler(order, out), q, 1e-6)) << label;
          EXPECT_LE(std::abs(out[1]), 90 * kDeg + 1e-12) << label;
          if (std::abs(b) <= 89) {
            EXPECT_NEAR(out[0], in[0], 1e-9) << label;
            EXPECT_NEAR(out[1], in[1], 1e-9) << label;
            EXPECT_NEAR(out[2], in[2], 1e-9) << label;
          }
        }
      }
    }
  }
}

TEST(Euler, GimbalLockPutsTheTwistInTheFirstAngle) {
  for (const EulerOrder& order : kAllOrders) {
    for (double middle : {-90.0, 90.0}) {
      const glm::dquat q = QuatFromEuler(order, {40 * kDeg, middle * kDeg, 25 * kDeg});
      const std::array<double, 3> out = EulerFromQuat(order, q);
      EXPECT_EQ(out[2], 0.0) << ToString(order);
      EXPECT_NEAR(out[1], middle * kDeg, 1e-6) << ToString(order);
      EXPECT_TRUE(RotationNear(QuatFromEuler(order, out), q, 1e-6)) << ToString(order);
    }
  }
}

TEST(Euler, AcceptsEitherQuaternionSign) {
  const glm::dquat q = QuatFromEuler(kEulerZYX, {10 * kDeg, 20 * kDeg, 30 * kDeg});
  const std::array<double, 3> a = EulerFromQuat(kEulerZYX, q);
  const std::array<double, 3> b = EulerFromQuat(kEulerZYX, -q);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(a[i], b[i], 1e-12);
  EXPECT_NEAR(a[0], 10 * kDeg, 1e-12);
}

}  // namespace
}  // namespace animera
