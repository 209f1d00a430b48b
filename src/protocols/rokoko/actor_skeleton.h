// SPDX-License-Identifier: MIT
//
// The skeleton a Rokoko actor is announced with: the built-in rokoko character (rig/rokoko_skeleton.h),
// scaled to the actor's dimensions when the frame gives them. Studio streams each joint's world
// position too, but the rotations alone drive a retarget, and the built-in's offsets are exact where
// positions would have to be averaged over frames; what an actor's proportions change is how high the
// hip stands and how long the limbs are, which the dimensions say: the legs (the hip's height and every
// joint from the upper legs down) scale with hipHeight, the rest (the spine and everything on it, the
// head's top included) with totalHeight - hipHeight.
#pragma once

#include <cstdint>

#include "base/result.h"
#include "rig/skeleton.h"

namespace animera::rokoko {

struct BodyScale {
  double legs = 1, upper = 1;  // factors on the built-in's lengths
  friend bool operator==(const BodyScale&, const BodyScale&) = default;
};

// From an actor's dimensions in metres (0 where a frame gives none). Without a positive hip height the
// built-in's own proportions; without a total height above the hip, the legs' factor for the rest too.
// Factors within 1e-4 of 1 are 1, so that the built-in's own dimensions give the built-in exactly.
BodyScale ScaleFor(double hip_height, double total_height);

// The built-in scaled; an error when a scaled length is beyond what a skeleton may hold.
Result<Skeleton> ScaledSkeleton(const BodyScale& scale);

// Equal for equal scales, never 0.
uint64_t Fingerprint(const BodyScale& scale);

}  // namespace animera::rokoko
