// SPDX-License-Identifier: MIT
//
// A Rokoko frame's world rotations as the local rotations the engine takes: L_j = W_parent^-1 W_j, the
// root's L = W_hip, against a skeleton whose rest rotations are the Smartsuit T-pose's relative ones
// (rig/rokoko_skeleton.h), so a performer standing in the T-pose gives each joint its rest rotation. A
// joint the frame does not carry (fingers without gloves, the body with gloves alone) holds its rest
// rotation relative to its parent: its stand-in world rotation is W_parent r_j, from which its
// children's locals are taken. Computed in double.
//
// Frame path: allocation-free.
#pragma once

#include <cstdint>
#include <span>

#include "math/quat.h"
#include "protocols/drop_reason.h"
#include "rig/skeleton.h"

namespace animera::rokoko {

// world[j] is joint j's world rotation where bit j of `present` is set. Writes `local` (the skeleton's
// size, at most 64 joints) and returns kNone, or kNonFinite / kNotNormalized for a world rotation that
// is not finite or farther than kNormTolerance from unit length (the others are renormalised).
DropReason LocalRotations(const Skeleton& skeleton, std::span<const Quat> world, uint64_t present, std::span<Quat> local);

}  // namespace animera::rokoko
