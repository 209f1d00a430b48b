// SPDX-License-Identifier: MIT
//
// Spherical linear interpolation of rotations, the one every room interpolates with: delivery timing
// (timing/), smoothing, and the file readers' key sampling (io/key_sampling.h).
#pragma once

#include <glm/gtc/quaternion.hpp>

#include "math/quat.h"

namespace animera {

// Unit quaternions whose dot product is above this are interpolated by normalised lerp: they are
// rotations less than 2e-3 rad apart, where lerp strays from the arc by less than 1e-10 rad and the
// sine formula would divide by a sine near zero.
inline constexpr double kSlerpLerpAbove = 0.9999995;

// The rotation a fraction `u` of the way from `a` to `b` along the shorter arc (u = 0: a, u = 1: b), at
// constant angular velocity: the angle from `a` is u times the angle from `a` to `b`. `b` and `-b` give
// the same rotation. `a` and `b` must be unit; the result is unit.
glm::dquat Slerp(const glm::dquat& a, const glm::dquat& b, double u);

// The same for float rotations: normalised first, computed in double and rounded once, so the result
// is within one float rounding of the exact one.
Quat Slerp(const Quat& a, const Quat& b, double u);

}  // namespace animera
