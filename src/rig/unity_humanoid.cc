// SPDX-License-Identifier: MIT
//
// The Unity humanoid's bones, written once: the spine, then one side's eye, arm, fingers and leg with x
// outwards, mirrored for the left side.
//
// Lengths, for an adult 1.72 m tall, from Drillis and Contini's segment proportions (1966; fig. 4.1 of
// Winter, "Biomechanics and Motor Control of Human Movement"), as fractions of the height H: hip joint
// 0.530 H (0.91 m), knee 0.285 H (0.49), ankle 0.039 H (0.07), shoulder 0.818 H (1.41), chin 0.870 H
// (1.50), eyes 0.936 H (1.61), hand 0.108 H (0.19), foot 0.152 H (0.26). The arms are shorter than that
// figure's 0.186 H + 0.146 H, which would make the fingertip span 1.08 H: with shoulder joints at
// +-0.175, upper arm 0.28, forearm 0.25 and hand 0.182 the span is 1.77 m (1.03 H, a usual ratio).
// Phalanges of typical adult lengths, about those of Buryanov and Kotiuk (2010, "Proportions of hand
// segments"), rounded; index, ring and little finger 0.88, 0.95 and 0.74 of the middle finger. Unity's
// three thumb bones are its metacarpal and two phalanges. Eyes 64 mm apart (the adult interpupillary
// distance), hip joints 0.17 m apart.
#include "rig/unity_humanoid.h"

#include <array>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>

namespace animera {
namespace {

// A bone of the spine or of one side. On a side, x points outwards (the right side's +X), and a parent
// other than the spine's is the same side's.
struct Bone {
  const char* name;
  const char* parent;
  Vec3 offset;
  std::optional<Vec3> end_site = std::nullopt;
};

const Bone kSpine[] = {
    {"Hips", "", {0.0f, 0.96f, 0.0f}},
    {"Spine", "Hips", {0.0f, 0.09f, 0.0f}},
    {"Chest", "Spine", {0.0f, 0.12f, 0.0f}},
    {"UpperChest", "Chest", {0.0f, 0.13f, 0.0f}},
    {"Neck", "UpperChest", {0.0f, 0.13f, 0.0f}},                // at 1.43, just above the shoulders
    {"Head", "Neck", {0.0f, 0.10f, 0.0f}, Vec3(0.0f, 0.19f, 0.0f)},  // skull base at 1.53, crown at 1.72
};
const Bone kEye = {"Eye", "Head", {0.032f, 0.08f, 0.08f}, Vec3(0.0f, 0.0f, 0.02f)};  // at 1.61, looking along +Z
// The hinge in front of the ear, the chin at 1.50.
const Bone kJaw = {"Jaw", "Head", {0.0f, 0.02f, 0.02f}, Vec3(0.0f, -0.05f, 0.08f)};
const Bone kArm[] = {  // the arm at 1.39
    {"Shoulder", "UpperChest", {0.03f, 0.09f, 0.0f}},
    {"UpperArm", "Shoulder", {0.145f, 0.0f, 0.0f}},
    {"LowerArm", "UpperArm", {0.28f, 0.0f, 0.0f}},
    {"Hand", "LowerArm", {0.25f, 0.0f, 0.0f}},
};

// A finger: where its Proximal sits on the hand (index forward, little back), then the Intermediate's
// and the Distal's offsets and the Distal's end site, each a step along the finger.
struct Finger {
  const char* name;
  Vec3 proximal;
  std::array<Vec3, 3> steps;
};
const Finger kFingers[] = {
    // The thumb's Proximal (the metacarpal, from its carpometacarpal joint) a little beyond, forward of and
    // below the wrist; its steps are level at 45 degrees, equal outward x and forward z: 45, 31, 25 mm.
    {"Thumb", {0.025f, -0.01f, 0.025f}, {Vec3(0.032f, 0.0f, 0.032f), Vec3(0.022f, 0.0f, 0.022f), Vec3(0.018f, 0.0f, 0.018f)}},
    {"Index", {0.084f, 0.0f, 0.028f}, {Vec3(0.040f, 0.0f, 0.0f), Vec3(0.023f, 0.0f, 0.0f), Vec3(0.020f, 0.0f, 0.0f)}},
    // The middle finger's tip 0.182 from the wrist.
    {"Middle", {0.088f, 0.0f, 0.009f}, {Vec3(0.045f, 0.0f, 0.0f), Vec3(0.027f, 0.0f, 0.0f), Vec3(0.022f, 0.0f, 0.0f)}},
    {"Ring", {0.083f, 0.0f, -0.010f}, {Vec3(0.042f, 0.0f, 0.0f), Vec3(0.026f, 0.0f, 0.0f), Vec3(0.021f, 0.0f, 0.0f)}},
    {"Little", {0.076f, 0.0f, -0.028f}, {Vec3(0.033f, 0.0f, 0.0f), Vec3(0.018f, 0.0f, 0.0f), Vec3(0.019f, 0.0f, 0.0f)}},
};
const Bone kLeg[] = {
    {"UpperLeg", "Hips", {0.085f, -0.05f, 0.0f}},                               // hip joint at 0.91
    {"LowerLeg", "UpperLeg", {0.0f, -0.42f, 0.0f}},                             // knee at 0.49
    {"Foot", "LowerLeg", {0.0f, -0.42f, 0.0f}},                                 // ankle at 0.07
    {"Toes", "Foot", {0.0f, -0.05f, 0.13f}, Vec3(0.0f, -0.02f, 0.07f)},  // ball of the foot at 0.02, toe tip on y = 0
};

struct Side {
  const char* prefix;
  bool left;
};
constexpr Side kSides[] = {{"Left", true}, {"Right", false}};

// A side's vector in Unity space: x outwards is -X on the left. Zero stays +0, so the skeleton prints
// (as .skel, BVH or glTF) without a "-0".
Vec3 Outwards(Vec3 v, const Side& side) { return {side.left && v.x != 0.0f ? -v.x : v.x, v.y, v.z}; }

std::optional<Vec3> Outwards(const std::optional<Vec3>& v, const Side& side) {
  return v ? std::optional<Vec3>(Outwards(*v, side)) : std::nullopt;
}

void AddSideBone(SkeletonBuilder& builder, const Side& side, const Bone& bone, bool spine_parent) {
  builder.Add(side.prefix + std::string(bone.name), (spine_parent ? "" : side.prefix) + std::string(bone.parent),
              Outwards(bone.offset, side), kIdentityQuat, Outwards(bone.end_site, side));
}

Skeleton Build() {
  SkeletonBuilder builder("Unity");
  builder.SetAxes(kUnityAxes);
  for (const Bone& bone : kSpine) builder.Add(bone.name, bone.parent, bone.offset, kIdentityQuat, bone.end_site);
  for (const Side& side : kSides) AddSideBone(builder, side, kEye, true);
  builder.Add(kJaw.name, kJaw.parent, kJaw.offset, kIdentityQuat, kJaw.end_site);
  for (const Side& side : kSides) {
    for (const Bone& bone : kArm) AddSideBone(builder, side, bone, &bone == &kArm[0]);
    const std::string hand = side.prefix + std::string("Hand");
    for (const Finger& finger : kFingers) {
      const std::string prefix = side.prefix + std::string(finger.name);
      builder.Add(prefix + "Proximal", hand, Outwards(finger.proximal, side));
      builder.Add(prefix + "Intermediate", prefix + "Proximal", Outwards(finger.steps[0], side));
      builder.Add(prefix + "Distal", prefix + "Intermediate", Outwards(finger.steps[1], side), kIdentityQuat,
                  Outwards(finger.steps[2], side));
    }
  }
  for (const Side& side : kSides) {
    for (const Bone& bone : kLeg) AddSideBone(builder, side, bone, &bone == &kLeg[0]);
  }
  Result<Skeleton> skeleton = builder.Build("the Unity humanoid");
  if (!skeleton) {  // the table above is tested; a failure is a broken build, not a user error
    std::fprintf(stderr, "animera: %s\n", skeleton.message().c_str());
    std::abort();
  }
  return std::move(*skeleton);
}

}  // namespace

const Skeleton& UnityHumanoid() {
  static const Skeleton humanoid = Build();
  return humanoid;
}

}  // namespace animera
