// SPDX-License-Identifier: MIT
#include "rig/leg_roles.h"

#include <algorithm>
#include <array>
#include <string>
#include <string_view>

#include "rig/name_families.h"

namespace animera {
namespace {

enum class LegPart { kUpper, kLower, kFoot, kToes, kNone };

// The part a side-less normalised name plays, by whole words: "leg" alone is a lower leg (CMU, Mixamo).
LegPart PartOf(std::string_view word) {
  using P = LegPart;
  constexpr std::pair<std::string_view, P> kWords[] = {
      {"thigh", P::kUpper}, {"upleg", P::kUpper}, {"upperleg", P::kUpper}, {"leg1", P::kUpper}, {"femur", P::kUpper},
      {"shin", P::kLower},  {"calf", P::kLower},  {"knee", P::kLower},     {"lowerleg", P::kLower},
      {"leg2", P::kLower},  {"leg", P::kLower},   {"tibia", P::kLower},    {"foot", P::kFoot},
      {"ankle", P::kFoot},  {"toe", P::kToes},    {"toes", P::kToes},      {"ball", P::kToes}};
  for (const auto& [name, part] : kWords) {
    if (word == name) return part;
  }
  return P::kNone;
}

constexpr std::array<std::array<Role, 4>, 2> kRoles = {
    {{Role::kLeftUpperLeg, Role::kLeftLowerLeg, Role::kLeftFoot, Role::kLeftToes},
     {Role::kRightUpperLeg, Role::kRightLowerLeg, Role::kRightFoot, Role::kRightToes}}};

// The first joint strictly below `above` playing `part` on `side` (-1: none).
int FirstBelow(const Skeleton& s, const std::vector<std::array<LegPart, 2>>& parts, int above, int side, LegPart part) {
  for (size_t j = static_cast<size_t>(above) + 1; j < s.size(); ++j) {
    if (parts[j][side] == part && s.IsAncestorOrSelf(above, static_cast<int>(j))) return static_cast<int>(j);
  }
  return -1;
}

bool Plays(const std::vector<Role>& roles, Role role) { return std::find(roles.begin(), roles.end(), role) != roles.end(); }

void Give(std::vector<Role>& roles, int joint, Role role) {
  if (joint >= 0 && roles[joint] == Role::kCount && !Plays(roles, role)) roles[joint] = role;
}

}  // namespace

void AddLegRolesByName(const Skeleton& skeleton, std::vector<Role>& roles) {
  if (roles.size() != skeleton.size()) return;
  // Per joint, the part it names on each side (left, right).
  std::vector<std::array<LegPart, 2>> parts(skeleton.size(), {LegPart::kNone, LegPart::kNone});
  for (size_t j = 0; j < skeleton.size(); ++j) {
    const std::string name = NormalizeJointName(skeleton[j].name);
    for (int side = 0; side < 2; ++side) {
      const std::string_view marker = side == 0 ? "left" : "right";
      if (name.starts_with(marker)) parts[j][side] = PartOf(std::string_view(name).substr(marker.size()));
    }
  }
  std::array<int, 2> uppers = {-1, -1};
  for (int side = 0; side < 2; ++side) {
    for (size_t j = 0; j < skeleton.size(); ++j) {
      if (parts[j][side] != LegPart::kUpper) continue;
      const int upper = static_cast<int>(j);
      const int lower = FirstBelow(skeleton, parts, upper, side, LegPart::kLower);
      const int foot = lower < 0 ? -1 : FirstBelow(skeleton, parts, lower, side, LegPart::kFoot);
      if (foot < 0) continue;
      const std::array<int, 4> chain = {upper, lower, foot, FirstBelow(skeleton, parts, foot, side, LegPart::kToes)};
      for (int k = 0; k < 4; ++k) Give(roles, chain[k], kRoles[side][k]);
      uppers[side] = upper;
      break;
    }
  }
  if (uppers[0] < 0 || uppers[1] < 0) return;
  int hips = skeleton[uppers[0]].parent;
  while (hips != kNoParent && !skeleton.IsAncestorOrSelf(hips, uppers[1])) hips = skeleton[hips].parent;
  Give(roles, hips, Role::kHips);
}

}  // namespace animera
