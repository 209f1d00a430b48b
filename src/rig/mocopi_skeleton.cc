// SPDX-License-Identifier: MIT
#include "rig/mocopi_skeleton.h"

#include <cstdlib>

namespace animera {
namespace {

struct Bone {
  const char* name;
  int parent;
  Vec3 offset;
};

// Offsets rounded to 0.1 mm from the sample definition; the left side (+X) mirrors the right exactly there.
const Bone kBones[kMocopiBones] = {
    {"root", kNoParent, {0.0f, 0.9329f, 0.0f}},
    {"torso_1", 0, {0.0f, 0.0508f, -0.0115f}},
    {"torso_2", 1, {0.0f, 0.0562f, 0.0107f}},
    {"torso_3", 2, {0.0f, 0.0599f, 0.0012f}},
    {"torso_4", 3, {0.0f, 0.0651f, -0.0044f}},
    {"torso_5", 4, {0.0f, 0.0761f, -0.0151f}},
    {"torso_6", 5, {0.0f, 0.0950f, -0.0091f}},
    {"torso_7", 6, {0.0f, 0.1055f, 0.0158f}},
    {"neck_1", 7, {0.0f, 0.0479f, 0.0072f}},
    {"neck_2", 8, {0.0f, 0.0482f, 0.0042f}},
    {"head", 9, {0.0f, 0.0483f, 0.0077f}},
    {"l_shoulder", 7, {0.0123f, -0.0761f, 0.0753f}},
    {"l_up_arm", 11, {0.1295f, 0.0325f, -0.0327f}},
    {"l_low_arm", 12, {0.2921f, 0.0006f, 0.0014f}},
    {"l_hand", 13, {0.2423f, 0.0005f, 0.0011f}},
    {"r_shoulder", 7, {-0.0123f, -0.0761f, 0.0753f}},
    {"r_up_arm", 15, {-0.1295f, 0.0325f, -0.0327f}},
    {"r_low_arm", 16, {-0.2921f, 0.0006f, 0.0014f}},
    {"r_hand", 17, {-0.2423f, 0.0005f, 0.0011f}},
    {"l_up_leg", 0, {0.0924f, -0.0421f, 0.0203f}},
    {"l_low_leg", 19, {-0.0085f, -0.3877f, -0.0066f}},
    {"l_foot", 20, {-0.0233f, -0.4040f, -0.0605f}},
    {"l_toes", 21, {0.0078f, -0.0988f, 0.1250f}},
    {"r_up_leg", 0, {-0.0924f, -0.0421f, 0.0203f}},
    {"r_low_leg", 23, {0.0085f, -0.3877f, -0.0066f}},
    {"r_foot", 24, {0.0233f, -0.4040f, -0.0605f}},
    {"r_toes", 25, {-0.0078f, -0.0988f, 0.1250f}},
};

using enum Role;
constexpr FamilyJoint kFamily[] = {
    {kHips, "root"},          {kSpine, "torso_1"},       {kChest, "torso_4"},        {kUpperChest, "torso_7"},
    {kNeck, "neck_1"},        {kHead, "head"},           {kLeftShoulder, "l_shoulder"}, {kLeftUpperArm, "l_up_arm"},
    {kLeftLowerArm, "l_low_arm"}, {kLeftHand, "l_hand"}, {kRightShoulder, "r_shoulder"}, {kRightUpperArm, "r_up_arm"},
    {kRightLowerArm, "r_low_arm"}, {kRightHand, "r_hand"}, {kLeftUpperLeg, "l_up_leg"}, {kLeftLowerLeg, "l_low_leg"},
    {kLeftFoot, "l_foot"},    {kLeftToes, "l_toes"},     {kRightUpperLeg, "r_up_leg"}, {kRightLowerLeg, "r_low_leg"},
    {kRightFoot, "r_foot"},   {kRightToes, "r_toes"},
};

}  // namespace

std::span<const FamilyJoint> MocopiFamily() { return kFamily; }

const Skeleton& MocopiSkeleton() {
  static const Skeleton skeleton = [] {
    SkeletonBuilder builder("mocopi");
    builder.SetAxes(kMocopiAxes);
    for (const Bone& b : kBones) builder.Add(b.name, b.parent == kNoParent ? "" : kBones[b.parent].name, b.offset);
    Result<Skeleton> built = builder.Build("the mocopi skeleton");
    if (!built) std::abort();  // a table that does not build is a bug, caught by every test that loads it
    return std::move(*built);
  }();
  return skeleton;
}

}  // namespace animera
