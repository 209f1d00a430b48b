// SPDX-License-Identifier: MIT
//
// OptiTrack Motive's default skeleton as NatNet streams it: Motive's 21 bone names ("Motive" bone naming,
// the names third-party NatNet code uses: Hip, Ab, Chest, Neck, Head, the arms from LShoulder to LHand,
// the legs from LThigh to LToe), Motive's bone ids (1-based, the toes last: each bone's parent comes
// before it), plausible T-pose offsets for a 1.75 m performer: Y up, right-handed, facing +Z with the
// left side at +X, metres, every rest rotation identity. Motive has no end sites: NatNet sends none.
// It is the built-in character "natnet" (io/formats.h): what `play --as natnet` streams.
#pragma once

#include <cstdint>
#include <span>

#include "rig/name_families.h"
#include "rig/skeleton.h"

namespace animera {

inline constexpr AxisConvention kNatNetAxes{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 1.0};
inline constexpr size_t kNatNetBones = 21;

// Joint j is Motive's bone id j + 1. Built once, on first use (thread-safe).
const Skeleton& NatNetSkeleton();
// The bones' humanoid roles: Ab the spine, Chest the chest; Motive's skeleton has no upper chest.
std::span<const FamilyJoint> NatNetFamily();

}  // namespace animera
