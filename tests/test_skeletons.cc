// SPDX-License-Identifier: MIT
#include "test_skeletons.h"

#include <algorithm>

#include <gtest/gtest.h>

namespace animera::test {

// Parents first, as `grep -E 'ROOT|JOINT'` and the braces give them.
const std::vector<NameAndParent> kCmu0101 = {
    {"Hips", ""},
    {"LHipJoint", "Hips"},
    {"LeftUpLeg", "LHipJoint"},
    {"LeftLeg", "LeftUpLeg"},
    {"LeftFoot", "LeftLeg"},
    {"LeftToeBase", "LeftFoot"},
    {"RHipJoint", "Hips"},
    {"RightUpLeg", "RHipJoint"},
    {"RightLeg", "RightUpLeg"},
    {"RightFoot", "RightLeg"},
    {"RightToeBase", "RightFoot"},
    {"LowerBack", "Hips"},
    {"Spine", "LowerBack"},
    {"Spine1", "Spine"},
    {"Neck", "Spine1"},
    {"Neck1", "Neck"},
    {"Head", "Neck1"},
    {"LeftShoulder", "Spine1"},
    {"LeftArm", "LeftShoulder"},
    {"LeftForeArm", "LeftArm"},
    {"LeftHand", "LeftForeArm"},
    {"LeftFingerBase", "LeftHand"},
    {"LFingers", "LeftFingerBase"},
    {"LThumb", "LeftHand"},
    {"RightShoulder", "Spine1"},
    {"RightArm", "RightShoulder"},
    {"RightForeArm", "RightArm"},
    {"RightHand", "RightForeArm"},
    {"RightFingerBase", "RightHand"},
    {"RFingers", "RightFingerBase"},
    {"RThumb", "RightHand"},
};
const std::vector<NameAndParent> kBoxingToes = {
    {"Hips", ""},
    {"Ab", "Hips"},
    {"Chest", "Ab"},
    {"Neck", "Chest"},
    {"Head", "Neck"},
    {"LeftCollar", "Chest"},
    {"LeftShoulder", "LeftCollar"},
    {"LeftElbow", "LeftShoulder"},
    {"LeftWrist", "LeftElbow"},
    {"RightCollar", "Chest"},
    {"RightShoulder", "RightCollar"},
    {"RightElbow", "RightShoulder"},
    {"RightWrist", "RightElbow"},
    {"LeftHip", "Hips"},
    {"LeftKnee", "LeftHip"},
    {"LeftAnkle", "LeftKnee"},
    {"LeftToes", "LeftAnkle"},
    {"RightHip", "Hips"},
    {"RightKnee", "RightHip"},
    {"RightAnkle", "RightKnee"},
    {"RightToes", "RightAnkle"},
};


Skeleton BuildNamed(const std::vector<NameAndParent>& joints, const std::string& name) {
  SkeletonBuilder builder(name);
  for (const auto& [joint, parent] : joints) {
    builder.Add(joint, parent, parent.empty() ? Vec3(0) : Vec3(0, 1, 0));
  }
  Result<Skeleton> skeleton = builder.Build(name);
  EXPECT_TRUE(skeleton.ok()) << skeleton.message();
  return skeleton.ok() ? std::move(skeleton).value() : Skeleton();
}

namespace {

// A humanoid parent for each role (FamilySkeleton skips roles the family lacks).
Role ParentRole(Role role) {
  using enum Role;
  switch (role) {
    case kHips:
      return kCount;
    case kLeftShoulder:
    case kRightShoulder:
      return kUpperChest;
    case kLeftUpperLeg:
    case kRightUpperLeg:
      return kHips;
    case kLeftThumb1:
    case kLeftIndex1:
    case kLeftMiddle1:
    case kLeftRing1:
    case kLeftLittle1:
      return kLeftHand;
    case kRightThumb1:
    case kRightIndex1:
    case kRightMiddle1:
    case kRightRing1:
    case kRightLittle1:
      return kRightHand;
    default:
      return static_cast<Role>(static_cast<int>(role) - 1);  // the rest are chains in enum order
  }
}

}  // namespace

Skeleton FamilySkeleton(const NameFamily& family, std::vector<Role>& roles) {
  std::vector<FamilyJoint> rows;
  for (const FamilyJoint& row : family.joints) {
    if (!row.alias) rows.push_back(row);
  }
  std::sort(rows.begin(), rows.end(),
            [](const FamilyJoint& a, const FamilyJoint& b) { return a.role < b.role; });
  auto name_of = [&](Role role) -> std::string {
    for (const FamilyJoint& row : rows) {
      if (row.role == role) return std::string(row.joint);
    }
    return {};
  };
  std::vector<NameAndParent> joints;
  roles.clear();
  for (const FamilyJoint& row : rows) {
    std::string parent;
    for (Role p = ParentRole(row.role); p != Role::kCount && parent.empty(); p = ParentRole(p)) {
      parent = name_of(p);
    }
    joints.emplace_back(std::string(row.joint), parent);
    roles.push_back(row.role);
  }
  return BuildNamed(joints, std::string(family.id));
}

}  // namespace animera::test
