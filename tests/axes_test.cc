// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>

#include <glm/matrix.hpp>

#include "math/axes.h"

namespace animera {
namespace {

glm::dvec3 Apply(const AxisConvention& from, const AxisConvention& to, glm::dvec3 v) {
  return ConversionMatrix(from, to) * v;
}

void ExpectVec(glm::dvec3 got, glm::dvec3 want) {
  EXPECT_NEAR(got.x, want.x, 1e-12);
  EXPECT_NEAR(got.y, want.y, 1e-12);
  EXPECT_NEAR(got.z, want.z, 1e-12);
}

TEST(Axes, ParsesNamesAndSettings) {
  const AxisConvention unreal = ParseAxisConvention("unreal").value();
  EXPECT_EQ(unreal.up, Axis::kPosZ);
  EXPECT_EQ(unreal.forward, Axis::kPosX);
  EXPECT_EQ(unreal.handedness, Handedness::kLeft);
  EXPECT_EQ(unreal.units_per_meter, 100.0);
  const AxisConvention custom = ParseAxisConvention("unity,unit=cm").value();
  EXPECT_EQ(custom.handedness, Handedness::kLeft);
  EXPECT_EQ(custom.units_per_meter, 100.0);
  const AxisConvention spelled = ParseAxisConvention("up=z, forward=-y, hand=right, unit=m").value();
  EXPECT_EQ(spelled, ParseAxisConvention("blender").value());
  EXPECT_EQ(ParseAxisConvention(ToString(unreal)).value(), unreal);
}

TEST(Axes, RejectsNonsense) {
  EXPECT_FALSE(ParseAxisConvention("").ok());
  EXPECT_FALSE(ParseAxisConvention("maya3").ok());
  EXPECT_FALSE(ParseAxisConvention("up=w").ok());
  EXPECT_FALSE(ParseAxisConvention("up=y,forward=-y").ok());
  EXPECT_FALSE(ParseAxisConvention("unit=-3").ok());
  EXPECT_NE(ParseAxisConvention("hand=middle").message().find("hand=middle"), std::string::npos);
}

TEST(Axes, BvhToUnrealMapsUpForwardAndRightSides) {
  const AxisConvention bvh = kBvhAxes, unreal = ParseAxisConvention("unreal").value();
  ExpectVec(Apply(bvh, unreal, {0, 1, 0}), {0, 0, 1});  // up
  ExpectVec(Apply(bvh, unreal, {0, 0, 1}), {1, 0, 0});  // forward
  // The character's right: -X in right-handed Y-up facing +Z; +Y in Unreal.
  ExpectVec(Apply(bvh, unreal, {-1, 0, 0}), {0, 1, 0});
  EXPECT_LT(glm::determinant(ConversionMatrix(bvh, unreal)), 0);  // handedness differs: a mirror
}

TEST(Axes, UnitsScaleAndSameConventionIsIdentity) {
  const AxisConvention unity = ParseAxisConvention("unity").value();
  ExpectVec(Apply(kBvhAxes, unity, {0, 150, 0}), {0, 1.5, 0});
  ExpectVec(Apply(kBvhAxes, kBvhAxes, {1, 2, 3}), {1, 2, 3});
  EXPECT_GT(glm::determinant(ConversionMatrix(kBvhAxes, ParseAxisConvention("blender").value())), 0);
}

}  // namespace
}  // namespace animera
