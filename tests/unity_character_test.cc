// SPDX-License-Identifier: MIT
//
// The built-in "unity" character (rig/unity_humanoid.h, read through io's built-ins as every command
// reads it): the 55 Unity HumanBodyBones in VRM's normalised T-pose, in Unity space. VMC streams carry
// local rotations relative to exactly this rest pose, so the names, the hierarchy, the identity rest
// rotations and the axes are what make it a character a VMC stream drives as it is.
#include <algorithm>
#include <array>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "io/formats.h"
#include "io/skeleton_file.h"
#include "math/axes.h"
#include "rig/name_families.h"
#include "rig/skeleton.h"
#include "rig/unity_humanoid.h"
#include "test_support.h"

namespace animera {
namespace {

// Unity's HumanBodyBones, in the enum's order (UpperChest, added last, is 54).
constexpr std::array<std::string_view, 55> kHumanBodyBones = {
    "Hips", "LeftUpperLeg", "RightUpperLeg", "LeftLowerLeg", "RightLowerLeg", "LeftFoot", "RightFoot",
    "Spine", "Chest", "Neck", "Head", "LeftShoulder", "RightShoulder", "LeftUpperArm", "RightUpperArm",
    "LeftLowerArm", "RightLowerArm", "LeftHand", "RightHand", "LeftToes", "RightToes", "LeftEye", "RightEye",
    "Jaw",
    "LeftThumbProximal", "LeftThumbIntermediate", "LeftThumbDistal",
    "LeftIndexProximal", "LeftIndexIntermediate", "LeftIndexDistal",
    "LeftMiddleProximal", "LeftMiddleIntermediate", "LeftMiddleDistal",
    "LeftRingProximal", "LeftRingIntermediate", "LeftRingDistal",
    "LeftLittleProximal", "LeftLittleIntermediate", "LeftLittleDistal",
    "RightThumbProximal", "RightThumbIntermediate", "RightThumbDistal",
    "RightIndexProximal", "RightIndexIntermediate", "RightIndexDistal",
    "RightMiddleProximal", "RightMiddleIntermediate", "RightMiddleDistal",
    "RightRingProximal", "RightRingIntermediate", "RightRingDistal",
    "RightLittleProximal", "RightLittleIntermediate", "RightLittleDistal",
    "UpperChest",
};

// Unity's humanoid hierarchy: each bone's parent ("" for the root).
const std::map<std::string, std::string>& ExpectedParents() {
  static const std::map<std::string, std::string> parents = [] {
    std::map<std::string, std::string> p = {
        {"Hips", ""},
        {"Spine", "Hips"},
        {"Chest", "Spine"},
        {"UpperChest", "Chest"},
        {"Neck", "UpperChest"},
        {"Head", "Neck"},
        {"LeftEye", "Head"},
        {"RightEye", "Head"},
        {"Jaw", "Head"},
    };
    for (const std::string side : {"Left", "Right"}) {
      p[side + "Shoulder"] = "UpperChest";
      p[side + "UpperArm"] = side + "Shoulder";
      p[side + "LowerArm"] = side + "UpperArm";
      p[side + "Hand"] = side + "LowerArm";
      for (const std::string finger : {"Thumb", "Index", "Middle", "Ring", "Little"}) {
        p[side + finger + "Proximal"] = side + "Hand";
        p[side + finger + "Intermediate"] = side + finger + "Proximal";
        p[side + finger + "Distal"] = side + finger + "Intermediate";
      }
      p[side + "UpperLeg"] = "Hips";
      p[side + "LowerLeg"] = side + "UpperLeg";
      p[side + "Foot"] = side + "LowerLeg";
      p[side + "Toes"] = side + "Foot";
    }
    return p;
  }();
  return parents;
}

Skeleton LoadUnity() {
  Result<CharacterFile> file = LoadCharacter("unity", SkeletonOnly());
  EXPECT_TRUE(file.ok()) << file.message();
  return file.ok() ? std::move(file->skeleton) : Skeleton();
}

bool StartsWith(std::string_view s, std::string_view prefix) { return s.substr(0, prefix.size()) == prefix; }

// The world position of a joint's end site in the rest pose.
glm::dvec3 EndSitePosition(const Skeleton& s, const RestPose& rest, size_t j) {
  return rest.world_position[j] + rest.world_rotation[j] * glm::dvec3(*s[j].end_site);
}

// The built-in is rig's humanoid written as .skel and read back: the text loses nothing, and it is
// the file `animera inspect unity --out unity.skel` writes.
TEST(UnityCharacter, IsTheUnityHumanoidReadBackFromItsSkelText) {
  const Result<CharacterFile> file = LoadCharacter("unity", SkeletonOnly());
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->path, "built-in unity.skel");
  EXPECT_EQ(file->format, "skel");
  EXPECT_TRUE(file->skeleton == UnityHumanoid());
  EXPECT_EQ(FormatSkeletonFile(file->skeleton), FormatSkeletonFile(UnityHumanoid()));
  EXPECT_EQ(file->skeleton.name(), "Unity");
  EXPECT_EQ(file->channels.size(), 55u);
}

TEST(UnityCharacter, HasExactlyTheHumanBodyBones) {
  const Skeleton s = LoadUnity();
  ASSERT_EQ(s.size(), 55u);
  const std::set<std::string_view> bones(kHumanBodyBones.begin(), kHumanBodyBones.end());
  ASSERT_EQ(bones.size(), 55u) << "the test's list repeats a name";
  std::set<std::string> seen;
  for (const Joint& j : s.joints()) {
    EXPECT_TRUE(bones.count(j.name)) << "'" << j.name << "' is not a HumanBodyBones name";
    EXPECT_TRUE(seen.insert(j.name).second) << "'" << j.name << "' appears twice";
  }
  for (std::string_view bone : kHumanBodyBones) EXPECT_GE(s.Find(bone), 0) << bone << " is missing";
}

TEST(UnityCharacter, FollowsUnityHierarchyParentsFirst) {
  const Skeleton s = LoadUnity();
  ASSERT_EQ(s.size(), 55u);
  ASSERT_EQ(ExpectedParents().size(), 55u);
  EXPECT_EQ(s[0].name, "Hips");
  for (size_t j = 0; j < s.size(); ++j) {
    const auto expected = ExpectedParents().find(s[j].name);
    ASSERT_NE(expected, ExpectedParents().end()) << s[j].name;
    if (expected->second.empty()) {
      EXPECT_EQ(s[j].parent, kNoParent) << s[j].name;
      continue;
    }
    ASSERT_GE(s[j].parent, 0) << s[j].name << " has no parent";
    EXPECT_LT(s[j].parent, static_cast<int>(j)) << s[j].name << " comes before its parent";
    EXPECT_EQ(s[s[j].parent].name, expected->second) << "parent of " << s[j].name;
  }
}

TEST(UnityCharacter, RestRotationsAreIdentity) {
  const Skeleton s = LoadUnity();
  ASSERT_FALSE(s.empty());
  for (const Joint& j : s.joints()) {
    EXPECT_TRUE(test::RotationNear(j.rest_rotation, kIdentityQuat, 1e-7)) << j.name;
  }
  const RestPose rest = ComputeRestPose(s);
  for (size_t j = 0; j < s.size(); ++j) {
    EXPECT_TRUE(test::RotationNear(rest.world_rotation[j], glm::dquat(1, 0, 0, 0), 1e-7)) << s[j].name;
  }
}

TEST(UnityCharacter, UsesUnityAxes) {
  const Skeleton s = LoadUnity();
  ASSERT_FALSE(s.empty());
  EXPECT_EQ(s.axes().up, Axis::kPosY);
  EXPECT_EQ(s.axes().forward, Axis::kPosZ);
  EXPECT_EQ(s.axes().handedness, Handedness::kLeft);
  EXPECT_EQ(s.axes().units_per_meter, 1.0);
  const Result<AxisConvention> unity = ParseAxisConvention("unity");
  ASSERT_TRUE(unity.ok()) << unity.message();
  EXPECT_EQ(s.axes(), *unity) << ToString(s.axes());
}

TEST(UnityCharacter, LeafBonesHaveEndSites) {
  const Skeleton s = LoadUnity();
  ASSERT_FALSE(s.empty());
  std::vector<bool> has_child(s.size(), false);
  for (const Joint& j : s.joints()) {
    if (j.parent >= 0) has_child[j.parent] = true;
  }
  for (size_t j = 0; j < s.size(); ++j) {
    if (!has_child[j]) {
      EXPECT_TRUE(s[j].end_site.has_value()) << s[j].name << " is a leaf without an end site";
    }
  }
  ASSERT_GE(s.Find("Head"), 0);
  EXPECT_TRUE(s[s.Find("Head")].end_site.has_value()) << "Head needs an end site: its children are eyes and jaw";
}

TEST(UnityCharacter, IsMirrorSymmetric) {
  const Skeleton s = LoadUnity();
  ASSERT_EQ(s.size(), 55u);
  const RestPose rest = ComputeRestPose(s);
  size_t pairs = 0;
  for (size_t j = 0; j < s.size(); ++j) {
    const std::string& name = s[j].name;
    if (!StartsWith(name, "Left")) {
      if (!StartsWith(name, "Right")) {
        // Hips, spine, neck, head and jaw lie on the mirror plane.
        EXPECT_EQ(s[j].offset.x, 0.0f) << name;
        EXPECT_NEAR(rest.world_position[j].x, 0.0, 1e-12) << name;
      }
      continue;
    }
    const int r = s.Find("Right" + name.substr(4));
    ASSERT_GE(r, 0) << name << " has no Right counterpart";
    // The file's numbers themselves are mirrored, so the positions are too, to rounding.
    EXPECT_EQ(s[j].offset.x, -s[r].offset.x) << name;
    EXPECT_EQ(s[j].offset.y, s[r].offset.y) << name;
    EXPECT_EQ(s[j].offset.z, s[r].offset.z) << name;
    const glm::dvec3 left = rest.world_position[j], right = rest.world_position[r];
    EXPECT_NEAR(left.x, -right.x, 1e-9) << name;
    EXPECT_NEAR(left.y, right.y, 1e-9) << name;
    EXPECT_NEAR(left.z, right.z, 1e-9) << name;
    ASSERT_EQ(s[j].end_site.has_value(), s[r].end_site.has_value()) << name;
    if (s[j].end_site) {
      const glm::dvec3 left_end = EndSitePosition(s, rest, j), right_end = EndSitePosition(s, rest, r);
      EXPECT_NEAR(left_end.x, -right_end.x, 1e-9) << name;
      EXPECT_NEAR(left_end.y, right_end.y, 1e-9) << name;
      EXPECT_NEAR(left_end.z, right_end.z, 1e-9) << name;
    }
    ++pairs;
  }
  EXPECT_EQ(pairs, 24u);  // the eye, shoulder to hand, 15 finger bones and the leg's 4
}

TEST(UnityCharacter, StandsOnTheGroundAtAdultHeight) {
  const Skeleton s = LoadUnity();
  ASSERT_FALSE(s.empty());
  const RestPose rest = ComputeRestPose(s);
  double lowest = std::numeric_limits<double>::max(), highest = std::numeric_limits<double>::lowest();
  double lowest_end = std::numeric_limits<double>::max();
  for (size_t j = 0; j < s.size(); ++j) {
    lowest = std::min(lowest, rest.world_position[j].y);
    highest = std::max(highest, rest.world_position[j].y);
    if (s[j].end_site) {
      const double y = EndSitePosition(s, rest, j).y;
      lowest_end = std::min(lowest_end, y);
      lowest = std::min(lowest, y);
      highest = std::max(highest, y);
    }
  }
  EXPECT_NEAR(lowest_end, 0.0, 1e-6);
  EXPECT_NEAR(lowest, 0.0, 1e-6) << "a joint lies below the toes' end sites";
  EXPECT_GT(highest - lowest, 1.6);
  EXPECT_LT(highest - lowest, 1.85);
  const double hips = rest.world_position[0].y;
  EXPECT_GT(hips, 0.85);
  EXPECT_LT(hips, 1.05);
}

TEST(UnityCharacter, FacesForwardWithTheLeftSideAtNegativeX) {
  const Skeleton s = LoadUnity();
  ASSERT_FALSE(s.empty());
  const RestPose rest = ComputeRestPose(s);
  size_t left_arm = 0;
  for (size_t j = 0; j < s.size(); ++j) {
    const std::string& name = s[j].name;
    if (!StartsWith(name, "Left") || name == "LeftEye" || name.find("Leg") != std::string::npos ||
        name == "LeftFoot" || name == "LeftToes") {
      continue;
    }
    EXPECT_LT(rest.world_position[j].x, 0.0) << name;
    if (s[j].end_site) {
      EXPECT_LT(EndSitePosition(s, rest, j).x, 0.0) << name;
    }
    ++left_arm;
  }
  EXPECT_EQ(left_arm, 19u);  // shoulder, upper arm, lower arm, hand and 15 finger bones
  // Arms straight out: the hand lies on -X from the upper arm at the same height.
  const glm::dvec3 upper = rest.world_position[s.Find("LeftUpperArm")];
  const glm::dvec3 hand = rest.world_position[s.Find("LeftHand")];
  EXPECT_LT(hand.x - upper.x, -0.4);
  EXPECT_NEAR(hand.y, upper.y, 1e-6);
  EXPECT_NEAR(hand.z, upper.z, 1e-6);
  // The feet and the eyes point forward, along +Z.
  const int toes = s.Find("LeftToes"), foot = s.Find("LeftFoot");
  EXPECT_GT(rest.world_position[toes].z, rest.world_position[foot].z);
  EXPECT_GT(EndSitePosition(s, rest, s.Find("LeftEye")).z, rest.world_position[s.Find("LeftEye")].z);
  EXPECT_LT(rest.world_position[s.Find("LeftUpperLeg")].x, 0.0);
  EXPECT_LT(rest.world_position[s.Find("LeftEye")].x, 0.0);
}

TEST(UnityCharacter, NamesAreDetectedAsTheUnityFamily) {
  const Skeleton s = LoadUnity();
  ASSERT_FALSE(s.empty());
  const FamilyMatch match = DetectFamily(s);
  ASSERT_NE(match.family, nullptr);
  EXPECT_EQ(match.family->id, "unity");
  EXPECT_GE(match.matched, 52u);
  // Every bone with a humanoid role gets it; only the eyes and the jaw have none.
  const std::vector<Role> roles = AssignRoles(s, *match.family);
  ASSERT_EQ(roles.size(), s.size());
  for (size_t j = 0; j < s.size(); ++j) {
    const bool roleless = s[j].name == "LeftEye" || s[j].name == "RightEye" || s[j].name == "Jaw";
    EXPECT_EQ(roles[j] == Role::kCount, roleless) << s[j].name;
  }
}

}  // namespace
}  // namespace animera
