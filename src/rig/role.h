// SPDX-License-Identifier: MIT
//
// The humanoid roles joints can play: what naming families (rig/name_families.h) and character files
// that say so (VRM's humanoid map) assign, and what joint maps match by.
#pragma once

#include <cstdint>
#include <string_view>

namespace animera {

// Humanoid roles, ordered root to tips. Left and right limbs are separate roles.
enum class Role : uint8_t {
  kHips, kSpine, kChest, kUpperChest, kNeck, kHead,
  kLeftShoulder, kLeftUpperArm, kLeftLowerArm, kLeftHand,
  kRightShoulder, kRightUpperArm, kRightLowerArm, kRightHand,
  kLeftUpperLeg, kLeftLowerLeg, kLeftFoot, kLeftToes,
  kRightUpperLeg, kRightLowerLeg, kRightFoot, kRightToes,
  kLeftThumb1, kLeftThumb2, kLeftThumb3, kLeftIndex1, kLeftIndex2, kLeftIndex3,
  kLeftMiddle1, kLeftMiddle2, kLeftMiddle3, kLeftRing1, kLeftRing2, kLeftRing3,
  kLeftLittle1, kLeftLittle2, kLeftLittle3,
  kRightThumb1, kRightThumb2, kRightThumb3, kRightIndex1, kRightIndex2, kRightIndex3,
  kRightMiddle1, kRightMiddle2, kRightMiddle3, kRightRing1, kRightRing2, kRightRing3,
  kRightLittle1, kRightLittle2, kRightLittle3,
  kCount
};
std::string_view RoleName(Role role);

}  // namespace animera
