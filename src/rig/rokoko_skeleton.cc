// SPDX-License-Identifier: MIT
//
// The actor written as Studio would see it standing in its T-pose: each joint's world T-pose rotation
// (Rokoko's Smartsuit T-pose table, three decimals, normalised here) and world position. Offsets and
// rest rotations follow: offset = T_parent^-1 (p - p_parent), rest = T_parent^-1 T.
//
// Positions, for an adult 1.75 m tall: hip joint at 0.95, spine 1.05, chest 1.27, neck 1.48, skull base
// 1.57, crown 1.75; shoulders (clavicles) from 3 cm beside the midline at 1.43, arm joints at 0.17
// (upper arm 0.28, forearm 0.26, wrist at 0.71); hip joints 0.18 apart at 0.90, knees 0.49, ankles
// 0.08, the ball of the foot 12 cm forward at 0.02 and the toe tip 7 cm beyond. Fingers straight out
// with the palm down, phalanges of typical adult lengths; the thumb's first bone 30 degrees forward of
// the arm, as its T-pose rotation points it, the other two along the arm.
#include "rig/rokoko_skeleton.h"

#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

namespace animera {
namespace {

struct Row {
  std::string name;
  std::string parent;
  Quat tpose;                       // world rotation in the T-pose, as Rokoko's table gives it
  Vec3 at;                          // world position in the T-pose
  std::optional<Vec3> tip = std::nullopt;  // world position of the end site
};

// Rokoko's table, left and right: the rows the table gives per side.
struct SideTable {
  const char* prefix;
  float x;  // -1 on the left (-X), +1 on the right
  Quat shoulder, arm, leg, foot, thumb_proximal, thumb_rest;
};
const SideTable kSides[] = {
    {"left", -1.0f, {0, 0, 0.707f, -0.707f}, {-0.5f, -0.5f, 0.5f, -0.5f}, {0, 0.707f, 0, 0.707f}, {0, 0.707f, -0.707f, 0},
     {-0.561f, -0.701f, 0.430f, -0.092f}, {-0.653f, -0.653f, 0.271f, -0.271f}},
    {"right", 1.0f, {0, 0, 0.707f, 0.707f}, {0.5f, -0.5f, 0.5f, 0.5f}, {0, -0.707f, 0, 0.707f}, {0, -0.707f, 0.707f, 0},
     {0.561f, -0.701f, 0.430f, 0.092f}, {0.653f, -0.653f, 0.271f, 0.271f}},
};
constexpr Quat kUp{0, 0, 1, 0};  // the spine's T-pose: local -Y up

// A finger on the left hand (x outwards, so negated for the left): its Proximal, Medial, Distal and tip.
struct Finger {
  const char* name;
  Vec3 joints[4];
};
const Finger kFingers[] = {
    {"Thumb", {{0.730f, 1.42f, 0.025f}, {0.765f, 1.42f, 0.045f}, {0.797f, 1.42f, 0.045f}, {0.825f, 1.42f, 0.045f}}},
    {"Index", {{0.800f, 1.43f, 0.030f}, {0.845f, 1.43f, 0.030f}, {0.870f, 1.43f, 0.030f}, {0.890f, 1.43f, 0.030f}}},
    {"Middle", {{0.805f, 1.43f, 0.010f}, {0.855f, 1.43f, 0.010f}, {0.883f, 1.43f, 0.010f}, {0.905f, 1.43f, 0.010f}}},
    {"Ring", {{0.800f, 1.43f, -0.010f}, {0.846f, 1.43f, -0.010f}, {0.872f, 1.43f, -0.010f}, {0.892f, 1.43f, -0.010f}}},
    {"Little", {{0.790f, 1.43f, -0.030f}, {0.826f, 1.43f, -0.030f}, {0.846f, 1.43f, -0.030f}, {0.863f, 1.43f, -0.030f}}},
};
const char* const kSegments[] = {"Proximal", "Medial", "Distal"};

Vec3 Side(const SideTable& s, Vec3 outward) { return Vec3(s.x * outward.x, outward.y, outward.z); }

std::vector<Row> Rows() {
  std::vector<Row> rows = {
      {"hip", "", kIdentityQuat, {0, 0.95f, 0}},
      {"spine", "hip", kUp, {0, 1.05f, 0}},
      {"chest", "spine", kUp, {0, 1.27f, 0}},
      {"neck", "chest", kUp, {0, 1.48f, 0}},
      {"head", "neck", kUp, {0, 1.57f, 0}, Vec3(0, 1.75f, 0)},
  };
  for (const SideTable& s : kSides) {
    const std::string p = s.prefix;
    rows.push_back({p + "Shoulder", "chest", s.shoulder, Side(s, {0.03f, 1.43f, 0})});
    rows.push_back({p + "UpperArm", p + "Shoulder", s.arm, Side(s, {0.17f, 1.43f, 0})});
    rows.push_back({p + "LowerArm", p + "UpperArm", s.arm, Side(s, {0.45f, 1.43f, 0})});
    rows.push_back({p + "Hand", p + "LowerArm", s.arm, Side(s, {0.71f, 1.43f, 0})});
  }
  for (const SideTable& s : kSides) {
    const std::string p = s.prefix;
    rows.push_back({p + "UpLeg", "hip", s.leg, Side(s, {0.09f, 0.90f, 0})});
    rows.push_back({p + "Leg", p + "UpLeg", s.leg, Side(s, {0.09f, 0.49f, 0})});
    rows.push_back({p + "Foot", p + "Leg", s.foot, Side(s, {0.09f, 0.08f, 0})});
    rows.push_back({p + "Toe", p + "Foot", s.foot, Side(s, {0.09f, 0.02f, 0.12f}), Side(s, {0.09f, 0.02f, 0.19f})});
  }
  for (const SideTable& s : kSides) {
    const std::string p = s.prefix;
    for (const Finger& f : kFingers) {
      const bool thumb = std::string_view(f.name) == "Thumb";
      for (size_t k = 0; k < 3; ++k) {
        const Quat t = thumb ? (k == 0 ? s.thumb_proximal : s.thumb_rest) : s.arm;
        rows.push_back({p + f.name + kSegments[k], k == 0 ? p + "Hand" : p + f.name + kSegments[k - 1], t, Side(s, f.joints[k]),
                        k == 2 ? std::optional<Vec3>(Side(s, f.joints[3])) : std::nullopt});
      }
    }
  }
  return rows;
}

Skeleton Build(const std::vector<Joint>& joints) {
  SkeletonBuilder builder("rokoko");
  builder.SetAxes(kRokokoAxes);
  for (const Joint& j : joints) builder.Add(j);
  Result<Skeleton> built = builder.Build("the rokoko skeleton");
  if (!built) std::abort();  // a table that does not build is a bug, caught by every test that loads it
  return std::move(*built);
}

using enum Role;
constexpr FamilyJoint kFamily[] = {
    {kHips, "hip"},
    {kSpine, "spine"},
    {kChest, "chest"},
    {kNeck, "neck"},
    {kHead, "head"},
    {kLeftShoulder, "leftShoulder"},
    {kLeftUpperArm, "leftUpperArm"},
    {kLeftLowerArm, "leftLowerArm"},
    {kLeftHand, "leftHand"},
    {kRightShoulder, "rightShoulder"},
    {kRightUpperArm, "rightUpperArm"},
    {kRightLowerArm, "rightLowerArm"},
    {kRightHand, "rightHand"},
    {kLeftUpperLeg, "leftUpLeg"},
    {kLeftLowerLeg, "leftLeg"},
    {kLeftFoot, "leftFoot"},
    {kLeftToes, "leftToe"},
    {kRightUpperLeg, "rightUpLeg"},
    {kRightLowerLeg, "rightLeg"},
    {kRightFoot, "rightFoot"},
    {kRightToes, "rightToe"},
    {kLeftThumb1, "leftThumbProximal"},
    {kLeftThumb2, "leftThumbMedial"},
    {kLeftThumb3, "leftThumbDistal"},
    {kLeftIndex1, "leftIndexProximal"},
    {kLeftIndex2, "leftIndexMedial"},
    {kLeftIndex3, "leftIndexDistal"},
    {kLeftMiddle1, "leftMiddleProximal"},
    {kLeftMiddle2, "leftMiddleMedial"},
    {kLeftMiddle3, "leftMiddleDistal"},
    {kLeftRing1, "leftRingProximal"},
    {kLeftRing2, "leftRingMedial"},
    {kLeftRing3, "leftRingDistal"},
    {kLeftLittle1, "leftLittleProximal"},
    {kLeftLittle2, "leftLittleMedial"},
    {kLeftLittle3, "leftLittleDistal"},
    {kRightThumb1, "rightThumbProximal"},
    {kRightThumb2, "rightThumbMedial"},
    {kRightThumb3, "rightThumbDistal"},
    {kRightIndex1, "rightIndexProximal"},
    {kRightIndex2, "rightIndexMedial"},
    {kRightIndex3, "rightIndexDistal"},
    {kRightMiddle1, "rightMiddleProximal"},
    {kRightMiddle2, "rightMiddleMedial"},
    {kRightMiddle3, "rightMiddleDistal"},
    {kRightRing1, "rightRingProximal"},
    {kRightRing2, "rightRingMedial"},
    {kRightRing3, "rightRingDistal"},
    {kRightLittle1, "rightLittleProximal"},
    {kRightLittle2, "rightLittleMedial"},
    {kRightLittle3, "rightLittleDistal"},
};
static_assert(std::size(kFamily) == kRokokoJoints);

}  // namespace

std::span<const FamilyJoint> RokokoFamily() { return kFamily; }

const Skeleton& RokokoSkeleton() {
  static const Skeleton skeleton = [] {
    const std::vector<Row> rows = Rows();
    std::vector<glm::dquat> world(rows.size());
    std::vector<Joint> joints;
    for (size_t i = 0; i < rows.size(); ++i) {
      const Row& r = rows[i];
      world[i] = glm::normalize(ToGlmD(r.tpose));
      int parent = kNoParent;
      for (size_t k = 0; k < i; ++k) parent = rows[k].name == r.parent ? static_cast<int>(k) : parent;
      if (parent == kNoParent && !r.parent.empty()) std::abort();  // parents come first
      Joint j;
      j.name = r.name;
      j.parent = parent;
      const glm::dquat parent_world = parent == kNoParent ? glm::dquat(1, 0, 0, 0) : world[parent];
      const glm::dvec3 parent_at = parent == kNoParent ? glm::dvec3(0.0) : glm::dvec3(rows[parent].at);
      j.offset = Vec3(glm::conjugate(parent_world) * (glm::dvec3(r.at) - parent_at));
      j.rest_rotation = FromGlm(glm::normalize(glm::conjugate(parent_world) * world[i]));
      if (r.tip) j.end_site = Vec3(glm::conjugate(world[i]) * (glm::dvec3(*r.tip) - glm::dvec3(r.at)));
      joints.push_back(std::move(j));
    }
    // The builder renormalises rest rotations in float; built again from its own output until that
    // changes nothing, so the skeleton read back from its .skel file is this one exactly.
    Skeleton built = Build(joints);
    for (int pass = 0; pass < 8; ++pass) {
      Skeleton again = Build(built.joints());
      if (again == built) return built;
      built = std::move(again);
    }
    std::abort();
  }();
  return skeleton;
}

}  // namespace animera
