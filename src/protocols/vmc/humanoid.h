// SPDX-License-Identifier: MIT
//
// The skeleton VMC speaks of: Unity's humanoid, whose 55 HumanBodyBones names are the bone names of
// /VMC/Ext/Bone/Pos, in VRM's normalised T-pose. It is the built-in character "unity"
// (io/characters/unity.skel), so the hierarchy is written down once.
#pragma once

#include <string_view>

#include "rig/skeleton.h"

namespace animera::vmc {

// Loaded once, on first use (thread-safe); never empty: the built-in character is part of the build.
const Skeleton& Humanoid();
// The joint of Humanoid() with this HumanBodyBones name, or -1. Allocation-free.
int HumanoidBone(std::string_view name);

}  // namespace animera::vmc
