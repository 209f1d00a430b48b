// SPDX-License-Identifier: MIT
//
// The skeletons mocap systems stream, one row per system: its built-in character (io/formats.h finds it
// by the row's name: `animera inspect mocopi`, `retarget --target xsens`) and the family of its joint
// names (rig/name_families.h), so presets and automatic maps know its joints' roles. To add a system:
// its skeleton in a file of its own here, and one row in system_skeletons.cc.
#pragma once

#include <span>
#include <string_view>

#include "rig/name_families.h"
#include "rig/skeleton.h"

namespace animera {

struct SystemSkeleton {
  std::string_view name;          // the built-in character and the family's id: "mocopi"
  std::string_view description;   // the family's description
  const Skeleton& (*skeleton)();  // built once, on first use
  std::span<const FamilyJoint> joints;  // its naming family's rows
};

std::span<const SystemSkeleton> SystemSkeletons();

}  // namespace animera
