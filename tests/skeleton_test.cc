// SPDX-License-Identifier: MIT
#include "rig/skeleton.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "test_support.h"

namespace animera {
namespace {

using test::RotationNear;

::testing::AssertionResult Mentions(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << part << "\"";
}

constexpr double kHalfSqrt2 = 0.70710678118654752440;

Joint MakeJoint(std::string name, int parent, Vec3 offset = Vec3(0.0f), Quat rest = kIdentityQuat) {
  return Joint{std::move(name), parent, offset, rest, std::nullopt};
}

TEST(Skeleton, BuildsValidSkeleton) {
  SkeletonBuilder builder("rig");
  builder.SetAxes(AxisConvention{Axis::kPosZ, Axis::kPosX, Handedness::kLeft, 1.0});
  builder.Add("Hips", "", Vec3(0, 90, 0));
  builder.Add("Spine", "Hips", Vec3(0, 10, 0));
  builder.Add("Head", "Spine", Vec3(0, 30, 0), kIdentityQuat, Vec3(0, 15, 0));
  builder.Add(MakeJoint("LeftLeg", 0, Vec3(8, -5, 0)));
  Result<Skeleton> built = builder.Build("rig.skel");
  ASSERT_TRUE(built.ok()) << built.message();
  const Skeleton& s = *built;
  ASSERT_EQ(s.size(), 4u);
  EXPECT_EQ(s.name(), "rig");
  EXPECT_EQ(s.axes().up, Axis::kPosZ);
  EXPECT_EQ(s[0].parent, kNoParent);
  EXPECT_EQ(s[1].parent, 0);
  EXPECT_EQ(s[2].parent, 1);
  EXPECT_EQ(s[3].parent, 0);
  EXPECT_EQ(s[2].offset, Vec3(0, 30, 0));
  ASSERT_TRUE(s[2].end_site.has_value());
  EXPECT_EQ(*s[2].end_site, Vec3(0, 15, 0));
  EXPECT_FALSE(s[1].end_site.has_value());
  EXPECT_EQ(s.Find("Head"), 2);
  EXPECT_EQ(s.Find("Nope"), -1);
  EXPECT_TRUE(s.IsAncestorOrSelf(0, 2));
  EXPECT_TRUE(s.IsAncestorOrSelf(2, 2));
  EXPECT_FALSE(s.IsAncestorOrSelf(3, 2));
  EXPECT_EQ(s.Depth(2), 2);
}

TEST(Skeleton, RejectsTwoRoots) {
  SkeletonBuilder builder;
  builder.Add("Hips", "", Vec3(0.0f));
  builder.Add("Prop", "", Vec3(0.0f));
  Result<Skeleton> built = builder.Build("two.skel");
  ASSERT_FALSE(built.ok());
  EXPECT_TRUE(Mentions(built.message(), "two.skel"));
  EXPECT_TRUE(Mentions(built.message(), "'Prop'"));
  EXPECT_TRUE(Mentions(built.message(), "Hips"));
}

TEST(Skeleton, RejectsCycleNamingItsJoints) {
  SkeletonBuilder builder;
  builder.Add(MakeJoint("Hips", kNoParent));
  builder.Add(MakeJoint("Arm", 2));
  builder.Add(MakeJoint("Hand", 1));
  Result<Skeleton> built = builder.Build("cycle.skel");
  ASSERT_FALSE(built.ok());
  EXPECT_TRUE(Mentions(built.message(), "cycle"));
  EXPECT_TRUE(Mentions(built.message(), "Arm"));
  EXPECT_TRUE(Mentions(built.message(), "Hand"));
  EXPECT_FALSE(Mentions(built.message(), "Hips"));
}

TEST(Skeleton, RejectsSelfParent) {
  SkeletonBuilder builder;
  builder.Add(MakeJoint("Hips", kNoParent));
  builder.Add(MakeJoint("Loop", 1));
  Result<Skeleton> built = builder.Build();
  ASSERT_FALSE(built.ok());
  EXPECT_TRUE(Mentions(built.message(), "'Loop'"));
}

TEST(Skeleton, RejectsParentAfterChild) {
  SkeletonBuilder builder;
  builder.Add("Hips", "", Vec3(0.0f));
  builder.Add("Hand", "Arm", Vec3(0.0f));
  builder.Add("Arm", "Hips", Vec3(0.0f));
  Result<Skeleton> built = builder.Build("order.skel");
  ASSERT_FALSE(built.ok());
  EXPECT_TRUE(Mentions(built.message(), "'Hand'"));
  EXPECT_TRUE(Mentions(built.message(), "'Arm'"));
  EXPECT_TRUE(Mentions(built.message(), "after"));
}

TEST(Skeleton, RejectsUnknownParent) {
  SkeletonBuilder builder;
  builder.Add("Hips", "", Vec3(0.0f));
  builder.Add("Spine", "Pelvis", Vec3(0.0f));
  Result<Skeleton> built = builder.Build("unknown.skel");
  ASSERT_FALSE(built.ok());
  EXPECT_TRUE(Mentions(built.message(), "'Spine'"));
  EXPECT_TRUE(Mentions(built.message(), "'Pelvis'"));
}

TEST(Skeleton, RejectsParentIndexOutOfRange) {
  SkeletonBuilder builder;
  builder.Add(MakeJoint("Hips", kNoParent));
  builder.Add(MakeJoint("Spine", 7));
  Result<Skeleton> built = builder.Build();
  ASSERT_FALSE(built.ok());
  EXPECT_TRUE(Mentions(built.message(), "'Spine'"));
}

TEST(Skeleton, RejectsDuplicateNames) {
  SkeletonBuilder builder;
  builder.Add("Hips", "", Vec3(0.0f));
  builder.Add("Spine", "Hips", Vec3(0.0f));
  builder.Add("Spine", "Hips", Vec3(0.0f));
  Result<Skeleton> built = builder.Build("dup.skel");
  ASSERT_FALSE(built.ok());
  EXPECT_TRUE(Mentions(built.message(), "dup.skel"));
  EXPECT_TRUE(Mentions(built.message(), "'Spine'"));
}

// A joint without a name is named by its position.
TEST(Skeleton, RejectsEmptyName) {
  SkeletonBuilder builder;
  builder.Add("Hips", "", Vec3(0.0f));
  builder.Add("", "Hips", Vec3(0.0f));
  Result<Skeleton> built = builder.Build("empty.skel");
  ASSERT_FALSE(built.ok());
  EXPECT_TRUE(Mentions(built.message(), "#1"));
  EXPECT_TRUE(Mentions(built.message(), "no name"));
}

TEST(Skeleton, RejectsNonFiniteOffset) {
  SkeletonBuilder builder;
  builder.Add("Hips", "", Vec3(0.0f));
  builder.Add("Knee", "Hips", Vec3(0.0f, std::numeric_limits<float>::quiet_NaN(), 0.0f));
  Result<Skeleton> built = builder.Build();
  ASSERT_FALSE(built.ok());
  EXPECT_TRUE(Mentions(built.message(), "'Knee'"));
  EXPECT_TRUE(Mentions(built.message(), "offset"));

  SkeletonBuilder infinite;
  infinite.Add("Hips", "", Vec3(std::numeric_limits<float>::infinity(), 0.0f, 0.0f));
  Result<Skeleton> built_infinite = infinite.Build();
  ASSERT_FALSE(built_infinite.ok());
  EXPECT_TRUE(Mentions(built_infinite.message(), "'Hips'"));
}

TEST(Skeleton, RejectsNonUnitRestRotation) {
  SkeletonBuilder builder;
  builder.Add("Hips", "", Vec3(0.0f));
  builder.Add("Elbow", "Hips", Vec3(0.0f), Quat{0.0f, 0.0f, 0.0f, 2.0f});
  Result<Skeleton> built = builder.Build();
  ASSERT_FALSE(built.ok());
  EXPECT_TRUE(Mentions(built.message(), "'Elbow'"));
  EXPECT_TRUE(Mentions(built.message(), "unit"));
}

TEST(Skeleton, RenormalisesNearlyUnitRestRotation) {
  SkeletonBuilder builder;
  builder.Add("Hips", "", Vec3(0.0f), Quat{0.0f, 0.0f, 0.0f, 1.0005f});
  Result<Skeleton> built = builder.Build();
  ASSERT_TRUE(built.ok()) << built.message();
  EXPECT_NEAR(Norm((*built)[0].rest_rotation), 1.0f, 1e-6f);
}

TEST(Skeleton, RejectsEmptySkeleton) {
  Result<Skeleton> built = SkeletonBuilder().Build("none.skel");
  ASSERT_FALSE(built.ok());
  EXPECT_TRUE(Mentions(built.message(), "none.skel"));
}

// Root at (0, 10, 0) turned 90 degrees about Z; a child 2 along its X; a grandchild turned 90 degrees
// about Y, 3 along the child's X. By hand: the root's X is world +Y, so the child sits at (0, 12, 0);
// the child has no rest rotation, so the grandchild sits 3 further up, at (0, 15, 0), and its world
// rotation is Rz(90) * Ry(90), which takes its own Z to world Y (Z -> X under Ry, X -> Y under Rz).
TEST(Skeleton, ComputesRestPoseOfChain) {
  const Quat about_z{0.0f, 0.0f, static_cast<float>(kHalfSqrt2), static_cast<float>(kHalfSqrt2)};
  const Quat about_y{0.0f, static_cast<float>(kHalfSqrt2), 0.0f, static_cast<float>(kHalfSqrt2)};
  SkeletonBuilder builder;
  builder.Add("Root", "", Vec3(0, 10, 0), about_z);
  builder.Add("Child", "Root", Vec3(2, 0, 0));
  builder.Add("Grandchild", "Child", Vec3(3, 0, 0), about_y);
  Result<Skeleton> built = builder.Build();
  ASSERT_TRUE(built.ok()) << built.message();
  const RestPose pose = ComputeRestPose(*built);
  ASSERT_EQ(pose.world_position.size(), 3u);
  const glm::dvec3 expected[] = {{0, 10, 0}, {0, 12, 0}, {0, 15, 0}};
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(pose.world_position[j].x, expected[j].x, 1e-6) << j;
    EXPECT_NEAR(pose.world_position[j].y, expected[j].y, 1e-6) << j;
    EXPECT_NEAR(pose.world_position[j].z, expected[j].z, 1e-6) << j;
  }
  EXPECT_TRUE(RotationNear(pose.world_rotation[1], ToGlmD(about_z), 1e-6));
  const glm::dvec3 grandchild_z = pose.world_rotation[2] * glm::dvec3(0, 0, 1);
  EXPECT_NEAR(grandchild_z.x, 0.0, 1e-6);
  EXPECT_NEAR(grandchild_z.y, 1.0, 1e-6);
  EXPECT_NEAR(grandchild_z.z, 0.0, 1e-6);

  // Replacement rest rotations: all identity puts the chain straight along +X from the root.
  const RestPose straight = ComputeRestPose(*built, std::vector<glm::dquat>(3, glm::dquat(1, 0, 0, 0)));
  EXPECT_NEAR(straight.world_position[2].x, 5.0, 1e-9);
  EXPECT_NEAR(straight.world_position[2].y, 10.0, 1e-9);
}

}  // namespace
}  // namespace animera
