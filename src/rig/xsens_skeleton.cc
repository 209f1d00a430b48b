// SPDX-License-Identifier: MIT
#include "rig/xsens_skeleton.h"

#include <cmath>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

namespace animera {
namespace {

constexpr int kPelvis = 0, kT8 = 4, kRightHandSegment = 10, kLeftHandSegment = 14;
constexpr int kLeftFingers = 23, kRightFingers = 43;

const XsensSegment kSegments[kXsensBodySegments + kXsensFingerSegments] = {
    {"Pelvis", kNoParent, ""},
    {"L5", kPelvis, ""},
    {"L3", 1, ""},
    {"T12", 2, ""},
    {"T8", 3, ""},
    {"Neck", kT8, ""},
    {"Head", 5, "pTopOfHead"},
    {"RightShoulder", kT8, ""},
    {"RightUpperArm", 7, ""},
    {"RightForeArm", 8, ""},
    {"RightHand", 9, "pRightTopOfHand"},
    {"LeftShoulder", kT8, ""},
    {"LeftUpperArm", 11, ""},
    {"LeftForeArm", 12, ""},
    {"LeftHand", 13, "pLeftTopOfHand"},
    {"RightUpperLeg", kPelvis, ""},
    {"RightLowerLeg", 15, ""},
    {"RightFoot", 16, ""},
    {"RightToe", 17, "pRightToe"},
    {"LeftUpperLeg", kPelvis, ""},
    {"LeftLowerLeg", 19, ""},
    {"LeftFoot", 20, ""},
    {"LeftToe", 21, "pLeftToe"},
    // Per hand: the carpus and the metacarpals of the second to fifth fingers hang from the hand, the
    // thumb's metacarpal from the carpus, every phalange from the bone before it.
    {"LeftCarpus", kLeftHandSegment, ""},
    {"LeftFirstMC", kLeftFingers, ""},
    {"LeftFirstPP", kLeftFingers + 1, ""},
    {"LeftFirstDP", kLeftFingers + 2, ""},
    {"LeftSecondMC", kLeftHandSegment, ""},
    {"LeftSecondPP", kLeftFingers + 4, ""},
    {"LeftSecondMP", kLeftFingers + 5, ""},
    {"LeftSecondDP", kLeftFingers + 6, ""},
    {"LeftThirdMC", kLeftHandSegment, ""},
    {"LeftThirdPP", kLeftFingers + 8, ""},
    {"LeftThirdMP", kLeftFingers + 9, ""},
    {"LeftThirdDP", kLeftFingers + 10, ""},
    {"LeftFourthMC", kLeftHandSegment, ""},
    {"LeftFourthPP", kLeftFingers + 12, ""},
    {"LeftFourthMP", kLeftFingers + 13, ""},
    {"LeftFourthDP", kLeftFingers + 14, ""},
    {"LeftFifthMC", kLeftHandSegment, ""},
    {"LeftFifthPP", kLeftFingers + 16, ""},
    {"LeftFifthMP", kLeftFingers + 17, ""},
    {"LeftFifthDP", kLeftFingers + 18, ""},
    {"RightCarpus", kRightHandSegment, ""},
    {"RightFirstMC", kRightFingers, ""},
    {"RightFirstPP", kRightFingers + 1, ""},
    {"RightFirstDP", kRightFingers + 2, ""},
    {"RightSecondMC", kRightHandSegment, ""},
    {"RightSecondPP", kRightFingers + 4, ""},
    {"RightSecondMP", kRightFingers + 5, ""},
    {"RightSecondDP", kRightFingers + 6, ""},
    {"RightThirdMC", kRightHandSegment, ""},
    {"RightThirdPP", kRightFingers + 8, ""},
    {"RightThirdMP", kRightFingers + 9, ""},
    {"RightThirdDP", kRightFingers + 10, ""},
    {"RightFourthMC", kRightHandSegment, ""},
    {"RightFourthPP", kRightFingers + 12, ""},
    {"RightFourthMP", kRightFingers + 13, ""},
    {"RightFourthDP", kRightFingers + 14, ""},
    {"RightFifthMC", kRightHandSegment, ""},
    {"RightFifthPP", kRightFingers + 16, ""},
    {"RightFifthMP", kRightFingers + 17, ""},
    {"RightFifthDP", kRightFingers + 18, ""},
};

const int kUnityOrder[kXsensBodySegments] = {0, 15, 16, 17, 18, 19, 20, 21, 22, 1, 2, 3, 4, 11, 12, 13, 14, 7, 8, 9, 10, 5, 6};

// The T-pose, in millimetres: each body segment's origin in MVN's global axes (proportions of MVN's
// model for an adult 1.80 m tall), and its tip relative to its origin.
struct Origin {
  Vec3 origin;
  Vec3 tip{0.0f};
};
const Origin kBody[kXsensBodySegments] = {
    {{0, 0, 932}},       {{-12, 0, 1037}},    {{-12, 0, 1154}},    {{-12, 0, 1261}},
    {{-12, 0, 1368}},    {{-12, 0, 1517}},    {{-12, 0, 1616}, {0, 0, 184}},
    {{-12, -33, 1452}},  {{-12, -186, 1452}}, {{-12, -513, 1452}}, {{-12, -781, 1452}, {0, -200, 0}},
    {{-12, 33, 1452}},   {{-12, 186, 1452}},  {{-12, 513, 1452}},  {{-12, 781, 1452}, {0, 200, 0}},
    {{0, -87, 932}},     {{0, -87, 485}},     {{0, -87, 48}},      {{174, -87, 0}, {50, 0, 0}},
    {{0, 87, 932}},      {{0, 87, 485}},      {{0, 87, 48}},       {{174, 87, 0}, {50, 0, 0}},
};
// The left hand's 20 finger segments relative to the hand's origin, in millimetres: the thumb forward
// and a little below the palm, the fingers from the index (forward) to the little finger (back).
const Vec3 kLeftFingerOrigins[kXsensFingerSegments / 2] = {
    {0, 15, 0},                                                            // carpus
    {20, 30, -10},  {40, 65, -15},  {55, 95, -15},                         // thumb
    {25, 30, 0},    {28, 100, 0},   {28, 143, 0},   {28, 168, 0},          // index
    {8, 30, 0},     {8, 100, 0},    {8, 150, 0},    {8, 178, 0},           // middle
    {-10, 30, 0},   {-10, 95, 0},   {-10, 140, 0},  {-10, 166, 0},         // ring
    {-28, 30, 0},   {-28, 85, 0},   {-28, 120, 0},  {-28, 140, 0},         // little
};

// Millimetres to metres on the 1/1024 m grid.
Vec3 Metres(Vec3 mm) {
  const auto grid = [](float v) { return std::round(v * 1.024f) / 1024.0f; };
  return Vec3(grid(mm.x), grid(mm.y), grid(mm.z));
}

Skeleton Build(bool fingers) {
  const size_t count = fingers ? std::size(kSegments) : kXsensBodySegments;
  std::vector<Vec3> origins(count);
  for (size_t i = 0; i < kXsensBodySegments; ++i) origins[i] = Metres(kBody[i].origin);
  for (size_t i = kXsensBodySegments; i < count; ++i) {
    const size_t finger = (i - kXsensBodySegments) % (kXsensFingerSegments / 2);
    const bool left = i < kRightFingers;
    Vec3 mm = kLeftFingerOrigins[finger];
    if (!left) mm.y = -mm.y;
    origins[i] = origins[left ? kLeftHandSegment : kRightHandSegment] + Metres(mm);
  }
  SkeletonBuilder builder("xsens");
  builder.SetAxes(kXsensAxes);
  for (size_t i = 0; i < count; ++i) {
    const XsensSegment& s = kSegments[i];
    const bool root = s.parent == kNoParent;
    std::optional<Vec3> tip;
    // With gloves the hands are no leaves: their tips are the fingers'.
    const bool hand = static_cast<int>(i) == kLeftHandSegment || static_cast<int>(i) == kRightHandSegment;
    if (i < kXsensBodySegments && !s.tip.empty() && !(fingers && hand)) tip = Metres(kBody[i].tip);
    builder.Add(std::string(s.name), root ? "" : std::string(kSegments[s.parent].name),
                root ? origins[i] : origins[i] - origins[static_cast<size_t>(s.parent)], kIdentityQuat, tip);
  }
  Result<Skeleton> built = builder.Build("the xsens skeleton");
  if (!built) std::abort();  // a table that does not build is a bug, caught by every test that loads it
  return std::move(*built);
}

using enum Role;
constexpr FamilyJoint kFamily[] = {
    {kHips, "Pelvis"},
    {kSpine, "L5"},
    {kChest, "T12"},
    {kUpperChest, "T8"},
    {kNeck, "Neck"},
    {kHead, "Head"},
    {kLeftShoulder, "LeftShoulder"},
    {kLeftUpperArm, "LeftUpperArm"},
    {kLeftLowerArm, "LeftForeArm"},
    {kLeftHand, "LeftHand"},
    {kRightShoulder, "RightShoulder"},
    {kRightUpperArm, "RightUpperArm"},
    {kRightLowerArm, "RightForeArm"},
    {kRightHand, "RightHand"},
    {kLeftUpperLeg, "LeftUpperLeg"},
    {kLeftLowerLeg, "LeftLowerLeg"},
    {kLeftFoot, "LeftFoot"},
    {kLeftToes, "LeftToe"},
    {kRightUpperLeg, "RightUpperLeg"},
    {kRightLowerLeg, "RightLowerLeg"},
    {kRightFoot, "RightFoot"},
    {kRightToes, "RightToe"},
};

}  // namespace

std::span<const XsensSegment> XsensSegments() { return kSegments; }
std::span<const int> XsensUnitySegmentOrder() { return kUnityOrder; }
std::span<const FamilyJoint> XsensFamily() { return kFamily; }

const Skeleton& XsensSkeleton() {
  static const Skeleton skeleton = Build(false);
  return skeleton;
}

const Skeleton& XsensSkeletonWithFingers() {
  static const Skeleton skeleton = Build(true);
  return skeleton;
}

}  // namespace animera
