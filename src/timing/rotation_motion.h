// SPDX-License-Identifier: MIT
//
// Rotations in motion: the geodesic between two rotations and its continuation past them. Computed in
// double and rounded once, so a float result is within one float rounding of the exact value.
//
// Constant angular velocity is the geodesic: q(t) = exp(t w / 2) q(0), whether w is taken in the parent's
// frame or the joint's own (q1 (q0^-1 q1)^s = (q1 q0^-1)^s q1). So interpolating at a fraction s of the
// way from q0 to q1, or extrapolating by s intervals past q1, is exact for constant angular velocity.
// Both take the short way: q and -q are the same rotation, and the arc used is the one under 180 degrees.
#pragma once

#include "math/quat.h"
#include "math/slerp.h"

namespace animera::timing {

// The rotation a fraction `s` of the way from `a` to `b` along the shorter arc (s = 0: a, s = 1: b):
// math/slerp.h's, named here too for the sites that call it as timing::Slerp.
using animera::Slerp;

// The motion from `a` to `b` continued: `s` more of the same step past `b` (s = 0: b; s = 1: b then
// the rotation from a to b once more). When that would turn the joint by more than `max_angle` radians
// from `b`, it turns by exactly `max_angle` in the same direction.
Quat Continue(const Quat& a, const Quat& b, double s, double max_angle);

// Angle in radians of the shorter rotation from `a` to `b` (math/quat.h's AngleBetween, renamed
// here for the sites that read better with it).
inline double Angle(const Quat& a, const Quat& b) { return AngleBetween(a, b); }

}  // namespace animera::timing
