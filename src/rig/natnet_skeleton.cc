// SPDX-License-Identifier: MIT
#include "rig/natnet_skeleton.h"

#include <cstdlib>

namespace animera {
namespace {

struct Bone {
  const char* name;
  int parent;
  Vec3 offset;
};

// The hip 0.95 m up; the ankles 0.10 m and the toes 0.03 m above the floor, 0.14 m ahead of the ankle;
// the head joint 1.55 m up. The left side (+X) mirrors the right.
const Bone kBones[kNatNetBones] = {
    {"Hip", kNoParent, {0.0f, 0.95f, 0.0f}},
    {"Ab", 0, {0.0f, 0.085f, -0.01f}},
    {"Chest", 1, {0.0f, 0.18f, 0.0f}},
    {"Neck", 2, {0.0f, 0.23f, 0.01f}},
    {"Head", 3, {0.0f, 0.105f, 0.02f}},
    {"LShoulder", 2, {0.035f, 0.17f, 0.0f}},
    {"LUArm", 5, {0.14f, 0.0f, 0.0f}},
    {"LFArm", 6, {0.28f, 0.0f, 0.0f}},
    {"LHand", 7, {0.25f, 0.0f, 0.0f}},
    {"RShoulder", 2, {-0.035f, 0.17f, 0.0f}},
    {"RUArm", 9, {-0.14f, 0.0f, 0.0f}},
    {"RFArm", 10, {-0.28f, 0.0f, 0.0f}},
    {"RHand", 11, {-0.25f, 0.0f, 0.0f}},
    {"LThigh", 0, {0.09f, 0.0f, 0.0f}},
    {"LShin", 13, {0.0f, -0.43f, 0.0f}},
    {"LFoot", 14, {0.0f, -0.42f, 0.0f}},
    {"RThigh", 0, {-0.09f, 0.0f, 0.0f}},
    {"RShin", 16, {0.0f, -0.43f, 0.0f}},
    {"RFoot", 17, {0.0f, -0.42f, 0.0f}},
    {"LToe", 15, {0.0f, -0.07f, 0.14f}},
    {"RToe", 18, {0.0f, -0.07f, 0.14f}},
};

using enum Role;
constexpr FamilyJoint kFamily[] = {
    {kHips, "Hip"},           {kSpine, "Ab"},           {kChest, "Chest"},          {kNeck, "Neck"},
    {kHead, "Head"},          {kLeftShoulder, "LShoulder"}, {kLeftUpperArm, "LUArm"}, {kLeftLowerArm, "LFArm"},
    {kLeftHand, "LHand"},     {kRightShoulder, "RShoulder"}, {kRightUpperArm, "RUArm"}, {kRightLowerArm, "RFArm"},
    {kRightHand, "RHand"},    {kLeftUpperLeg, "LThigh"}, {kLeftLowerLeg, "LShin"},  {kLeftFoot, "LFoot"},
    {kLeftToes, "LToe"},      {kRightUpperLeg, "RThigh"}, {kRightLowerLeg, "RShin"}, {kRightFoot, "RFoot"},
    {kRightToes, "RToe"},
};

}  // namespace

std::span<const FamilyJoint> NatNetFamily() { return kFamily; }

const Skeleton& NatNetSkeleton() {
  static const Skeleton skeleton = [] {
    SkeletonBuilder builder("natnet");
    builder.SetAxes(kNatNetAxes);
    for (const Bone& b : kBones) builder.Add(b.name, b.parent == kNoParent ? "" : kBones[b.parent].name, b.offset);
    Result<Skeleton> built = builder.Build("the natnet skeleton");
    if (!built) std::abort();  // a table that does not build is a bug, caught by every test that loads it
    return std::move(*built);
  }();
  return skeleton;
}

}  // namespace animera
