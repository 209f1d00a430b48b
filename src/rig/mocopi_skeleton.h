// SPDX-License-Identifier: MIT
//
// Sony mocopi's 27 bones (Sony's mocopi Technical Specifications: bone ids and names), with the parents
// and T-pose offsets of a real skeleton definition (the `skdf` sample of t-34400/mocopi_protocol_supplement):
// Y up, right-handed, the actor facing +Z with its left side at +X, metres; every rest rotation identity.
// It is the built-in character "mocopi" (io/formats.h): what `play --as mocopi` streams and what a
// mocopi stream looks like until its own definition arrives.
#pragma once

#include "rig/name_families.h"
#include "rig/skeleton.h"

namespace animera {

inline constexpr AxisConvention kMocopiAxes{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 1.0};
inline constexpr size_t kMocopiBones = 27;

// Joint j is bone id j. Built once, on first use (thread-safe).
const Skeleton& MocopiSkeleton();
// The bones' humanoid roles: torso_1 the spine, torso_4 the chest, torso_7 (the shoulders' parent) the
// upper chest, neck_1 the neck; torso_2, 3, 5, 6 and neck_2 have none.
std::span<const FamilyJoint> MocopiFamily();

}  // namespace animera
