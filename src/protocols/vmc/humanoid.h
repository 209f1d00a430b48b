// SPDX-License-Identifier: MIT
//
// The skeleton VMC speaks of: Unity's humanoid (rig/unity_humanoid.h), whose 55 HumanBodyBones names are
// the bone names of /VMC/Ext/Bone/Pos. It is also the built-in character "unity", so the hierarchy is
// written down once.
#pragma once

#include <string_view>

#include "rig/skeleton.h"
#include "rig/unity_humanoid.h"

namespace animera::vmc {

// Built once, on first use (thread-safe); never empty.
inline const Skeleton& Humanoid() { return UnityHumanoid(); }
// The joint of Humanoid() with this HumanBodyBones name, or -1. Allocation-free.
int HumanoidBone(std::string_view name);

}  // namespace animera::vmc
