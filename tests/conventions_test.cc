// SPDX-License-Identifier: MIT
//
// Pins each convention stated in math/quat.h with a case checkable by hand.
#include <cmath>
#include <cstddef>

#include <gtest/gtest.h>

#include "math/quat.h"
#include "test_support.h"

namespace animera {
namespace {

const double kHalfPi = 1.5707963267948966;

void ExpectVec(const glm::dvec3& got, const glm::dvec3& want) {
  EXPECT_NEAR(got.x, want.x, 1e-12);
  EXPECT_NEAR(got.y, want.y, 1e-12);
  EXPECT_NEAR(got.z, want.z, 1e-12);
}

TEST(Conventions, StorageIsXyzw) {
  EXPECT_EQ(offsetof(Quat, x), 0u);
  EXPECT_EQ(offsetof(Quat, w), 12u);
  const glm::dquat q = ToGlmD(Quat{0.1f, 0.2f, 0.3f, 0.9f});
  EXPECT_FLOAT_EQ(static_cast<float>(q.w), 0.9f);  // glm's constructor takes w first; ours does not
  EXPECT_FLOAT_EQ(static_cast<float>(q.x), 0.1f);
  // GLM stores x first too (no GLM_FORCE_QUAT_DATA_WXYZ), so the bytes match the wire.
  const glm::quat g(0.9f, 0.1f, 0.2f, 0.3f);
  EXPECT_EQ(reinterpret_cast<const float*>(&g)[0], 0.1f);
}

TEST(Conventions, ColumnVectorsRotateXToYAboutZ) {
  const glm::dquat z90 = glm::angleAxis(kHalfPi, glm::dvec3(0, 0, 1));
  ExpectVec(z90 * glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0));  // right-handed, counter-clockwise
}

TEST(Conventions, ProductAppliesRightOperandFirst) {
  const glm::dquat a = glm::angleAxis(kHalfPi, glm::dvec3(0, 0, 1));  // 90 about Z
  const glm::dquat b = glm::angleAxis(kHalfPi, glm::dvec3(1, 0, 0));  // 90 about X
  // b first: Y -> Z, then a leaves Z alone. (a first would give Y -> -X -> -X.)
  ExpectVec((a * b) * glm::dvec3(0, 1, 0), glm::dvec3(0, 0, 1));
  ExpectVec(a * (b * glm::dvec3(0, 1, 0)), glm::dvec3(0, 0, 1));
}

TEST(Conventions, FloatProductMatchesGlm) {
  const Quat a = FromGlm(glm::normalize(glm::dquat(0.3, -0.2, 0.9, 0.1)));
  const Quat b = FromGlm(glm::normalize(glm::dquat(-0.5, 0.4, 0.1, 0.7)));
  EXPECT_TRUE(test::RotationNear(a * b, FromGlm(ToGlmD(a) * ToGlmD(b)), 1e-6));
}

TEST(Conventions, WorldIsParentTimesLocal) {
  // Parent turned 90 about Z; child turned 90 about X in the parent's frame. The child's local Y axis
  // ends up along world... b first then a: Z (see above).
  const glm::dquat parent = glm::angleAxis(kHalfPi, glm::dvec3(0, 0, 1));
  const glm::dquat local = glm::angleAxis(kHalfPi, glm::dvec3(1, 0, 0));
  ExpectVec((parent * local) * glm::dvec3(0, 1, 0), glm::dvec3(0, 0, 1));
  // The child's local X axis is the parent's rotated X: world Y.
  ExpectVec((parent * local) * glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0));
}

TEST(Conventions, AngleBetweenIsSignAgnosticAndAccurateNearZero) {
  const glm::dquat q = glm::angleAxis(0.3, glm::normalize(glm::dvec3(1, 2, 3)));
  EXPECT_NEAR(AngleBetween(q, -q), 0.0, 1e-15);
  const glm::dquat tiny = glm::angleAxis(1e-7, glm::dvec3(0, 1, 0));
  EXPECT_NEAR(AngleBetween(q, q * tiny), 1e-7, 1e-12);  // acos(dot) would only resolve ~1e-8 rad steps badly
}

}  // namespace
}  // namespace animera
