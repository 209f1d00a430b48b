// SPDX-License-Identifier: MIT
#include "rig/axis_skeleton.h"

#include <cstdlib>
#include <optional>

namespace animera {
namespace {

struct Bone {
  const char* name;
  int parent;
  Vec3 offset;
  std::optional<Vec3> end_site = std::nullopt;
};

// The export's offsets and end sites as it writes them (0.01 mm); its left side mirrors its right exactly.
const Bone kBones[kAxisBones] = {
    {"Hips", kNoParent, {0.0f, 106.864f, 0.0f}},
    {"RightUpLeg", 0, {-10.835f, -1.834f, 0.0f}},
    {"RightLeg", 1, {0.0f, -48.18f, 0.0f}},
    {"RightFoot", 2, {0.0f, -48.18f, 0.0f}, {{0.0f, -8.67f, 19.719f}}},
    {"LeftUpLeg", 0, {10.835f, -1.834f, 0.0f}},
    {"LeftLeg", 4, {0.0f, -48.18f, 0.0f}},
    {"LeftFoot", 5, {0.0f, -48.18f, 0.0f}, {{0.0f, -8.67f, 19.719f}}},
    {"Spine", 0, {0.0f, 16.505f, 0.0f}},
    {"Spine1", 7, {0.0f, 11.212f, 0.0f}},
    {"Spine2", 8, {0.0f, 11.675f, 0.0f}},
    {"Spine3", 9, {0.0f, 11.212f, 0.0f}},
    {"Neck", 10, {0.0f, 11.983f, 0.0f}},
    {"Head", 11, {0.0f, 10.82f, 0.0f}, {{0.0f, 18.4f, 0.0f}}},
    {"RightShoulder", 10, {-3.629f, 7.989f, 0.0f}},
    {"RightArm", 13, {-14.516f, 0.0f, 0.0f}},
    {"RightForeArm", 14, {-30.33f, 0.0f, 0.0f}},
    {"RightHand", 15, {-29.79f, 0.0f, 0.0f}},
    {"RightHandThumb1", 16, {-2.85f, 0.218f, 3.573f}},
    {"RightHandThumb2", 17, {-4.217f, 0.0f, 0.0f}},
    {"RightHandThumb3", 18, {-2.93f, 0.0f, 0.0f}, {{-2.512f, 0.0f, 0.0f}}},
    {"RightInHandIndex", 16, {-3.692f, 0.582f, 2.266f}},
    {"RightHandIndex1", 20, {-5.974f, -0.105f, 1.144f}},
    {"RightHandIndex2", 21, {-4.145f, 0.0f, 0.0f}},
    {"RightHandIndex3", 22, {-2.35f, 0.0f, 0.0f}, {{-2.067f, 0.0f, 0.0f}}},
    {"RightInHandMiddle", 16, {-3.873f, 0.592f, 0.867f}},
    {"RightHandMiddle1", 24, {-5.925f, -0.096f, 0.359f}},
    {"RightHandMiddle2", 25, {-4.523f, 0.0f, 0.0f}},
    {"RightHandMiddle3", 26, {-2.835f, 0.0f, 0.0f}, {{-2.261f, 0.0f, 0.0f}}},
    {"RightInHandRing", 16, {-3.854f, 0.616f, -0.148f}},
    {"RightHandRing1", 28, {-5.307f, -0.025f, -0.548f}},
    {"RightHandRing2", 29, {-3.942f, 0.0f, 0.0f}},
    {"RightHandRing3", 30, {-2.735f, 0.0f, 0.0f}, {{-2.126f, 0.0f, 0.0f}}},
    {"RightInHandPinky", 16, {-3.62f, 0.537f, -1.376f}},
    {"RightHandPinky1", 32, {-4.742f, -0.025f, -1.249f}},
    {"RightHandPinky2", 33, {-3.157f, 0.0f, 0.0f}},
    {"RightHandPinky3", 34, {-1.995f, 0.0f, 0.0f}, {{-1.884f, 0.0f, 0.0f}}},
    {"LeftShoulder", 10, {3.629f, 7.989f, 0.0f}},
    {"LeftArm", 36, {14.516f, 0.0f, 0.0f}},
    {"LeftForeArm", 37, {30.33f, 0.0f, 0.0f}},
    {"LeftHand", 38, {29.79f, 0.0f, 0.0f}},
    {"LeftHandThumb1", 39, {2.85f, 0.218f, 3.573f}},
    {"LeftHandThumb2", 40, {4.217f, 0.0f, 0.0f}},
    {"LeftHandThumb3", 41, {2.93f, 0.0f, 0.0f}, {{2.512f, 0.0f, 0.0f}}},
    {"LeftInHandIndex", 39, {3.692f, 0.582f, 2.266f}},
    {"LeftHandIndex1", 43, {5.974f, -0.105f, 1.144f}},
    {"LeftHandIndex2", 44, {4.145f, 0.0f, 0.0f}},
    {"LeftHandIndex3", 45, {2.35f, 0.0f, 0.0f}, {{2.067f, 0.0f, 0.0f}}},
    {"LeftInHandMiddle", 39, {3.873f, 0.592f, 0.867f}},
    {"LeftHandMiddle1", 47, {5.925f, -0.096f, 0.359f}},
    {"LeftHandMiddle2", 48, {4.523f, 0.0f, 0.0f}},
    {"LeftHandMiddle3", 49, {2.835f, 0.0f, 0.0f}, {{2.261f, 0.0f, 0.0f}}},
    {"LeftInHandRing", 39, {3.854f, 0.616f, -0.148f}},
    {"LeftHandRing1", 51, {5.307f, -0.025f, -0.548f}},
    {"LeftHandRing2", 52, {3.942f, 0.0f, 0.0f}},
    {"LeftHandRing3", 53, {2.735f, 0.0f, 0.0f}, {{2.126f, 0.0f, 0.0f}}},
    {"LeftInHandPinky", 39, {3.62f, 0.537f, -1.376f}},
    {"LeftHandPinky1", 55, {4.742f, -0.025f, -1.249f}},
    {"LeftHandPinky2", 56, {3.157f, 0.0f, 0.0f}},
    {"LeftHandPinky3", 57, {1.995f, 0.0f, 0.0f}, {{1.884f, 0.0f, 0.0f}}},
};

using enum Role;
constexpr FamilyJoint kFamily[] = {
    {kHips, "Hips"},
    {kSpine, "Spine"},
    {kChest, "Spine2"},
    {kUpperChest, "Spine3"},
    {kNeck, "Neck"},
    {kHead, "Head"},
    {kLeftShoulder, "LeftShoulder"},
    {kLeftUpperArm, "LeftArm"},
    {kLeftLowerArm, "LeftForeArm"},
    {kLeftHand, "LeftHand"},
    {kRightShoulder, "RightShoulder"},
    {kRightUpperArm, "RightArm"},
    {kRightLowerArm, "RightForeArm"},
    {kRightHand, "RightHand"},
    {kLeftUpperLeg, "LeftUpLeg"},
    {kLeftLowerLeg, "LeftLeg"},
    {kLeftFoot, "LeftFoot"},
    {kRightUpperLeg, "RightUpLeg"},
    {kRightLowerLeg, "RightLeg"},
    {kRightFoot, "RightFoot"},
    {kLeftThumb1, "LeftHandThumb1"},
    {kLeftThumb2, "LeftHandThumb2"},
    {kLeftThumb3, "LeftHandThumb3"},
    {kLeftIndex1, "LeftHandIndex1"},
    {kLeftIndex2, "LeftHandIndex2"},
    {kLeftIndex3, "LeftHandIndex3"},
    {kLeftMiddle1, "LeftHandMiddle1"},
    {kLeftMiddle2, "LeftHandMiddle2"},
    {kLeftMiddle3, "LeftHandMiddle3"},
    {kLeftRing1, "LeftHandRing1"},
    {kLeftRing2, "LeftHandRing2"},
    {kLeftRing3, "LeftHandRing3"},
    {kLeftLittle1, "LeftHandPinky1"},
    {kLeftLittle2, "LeftHandPinky2"},
    {kLeftLittle3, "LeftHandPinky3"},
    {kRightThumb1, "RightHandThumb1"},
    {kRightThumb2, "RightHandThumb2"},
    {kRightThumb3, "RightHandThumb3"},
    {kRightIndex1, "RightHandIndex1"},
    {kRightIndex2, "RightHandIndex2"},
    {kRightIndex3, "RightHandIndex3"},
    {kRightMiddle1, "RightHandMiddle1"},
    {kRightMiddle2, "RightHandMiddle2"},
    {kRightMiddle3, "RightHandMiddle3"},
    {kRightRing1, "RightHandRing1"},
    {kRightRing2, "RightHandRing2"},
    {kRightRing3, "RightHandRing3"},
    {kRightLittle1, "RightHandPinky1"},
    {kRightLittle2, "RightHandPinky2"},
    {kRightLittle3, "RightHandPinky3"},
};

}  // namespace

std::span<const FamilyJoint> AxisFamily() { return kFamily; }

const Skeleton& AxisSkeleton() {
  static const Skeleton skeleton = [] {
    SkeletonBuilder builder("axis");
    builder.SetAxes(kBvhAxes);
    for (const Bone& b : kBones) {
      builder.Add(b.name, b.parent == kNoParent ? "" : kBones[b.parent].name, b.offset, kIdentityQuat, b.end_site);
    }
    Result<Skeleton> built = builder.Build("the Axis Neuron skeleton");
    if (!built) std::abort();  // a table that does not build is a bug, caught by every test that loads it
    return std::move(*built);
  }();
  return skeleton;
}

}  // namespace animera
