// SPDX-License-Identifier: MIT
//
// The floats of one Axis Neuron BVH frame: which are whose, and the pose they make. A frame carries, in
// order: with the reference bone, its X, Y, Z position and three rotation floats; then, with
// displacement, each bone's X, Y, Z position and three rotation floats, else the Hips' X, Y, Z position
// and each bone's three rotation floats. For Axis Neuron's 59 bones that is 180 floats, 186 with the
// reference bone, 354 with displacement and 360 with both: the count alone tells which.
//
// Rotation floats are degrees about the axes of the output's rotation order, in that order, and
// compose as BVH channels do (math/euler.h): for "YXZ", the order of Axis Neuron's BVH exports,
// L = Ry(a0) Rx(a1) Rz(a2).
// Positions are centimetres in BVH space. The reference bone, when sent, is taken as the Hips' parent:
// its rotation and position are composed into the root's. The other bones' positions (displacement) are
// not used: the skeleton's offsets are the stream's.
#pragma once

#include <cstddef>
#include <span>

#include "math/euler.h"
#include "math/quat.h"
#include "protocols/drop_reason.h"

namespace animera::axis {

struct ChannelLayout {
  bool displacement = false;  // every bone's position precedes its rotation
  bool reference = false;     // a reference bone's six floats come first
};

// The number of floats a frame of `bones` bones carries with `layout`.
size_t ChannelCount(size_t bones, ChannelLayout layout);

// The layout a frame of `count` floats has for `bones` bones; false when the count is none of the four.
bool LayoutOfCount(size_t bones, size_t count, ChannelLayout& layout);

// The rotation of three angles in degrees about `order`'s axes, listed order (R = R0 R1 R2).
Quat FromDegrees(EulerOrder order, float a0, float a1, float a2);

// Each bone's local rotation into `rotations` (one per bone) and the root's translation from `values`
// (ChannelCount(rotations.size(), layout) floats): kNonFinite for a NaN or infinite float anywhere in
// them, else kNone. Allocation-free.
DropReason ReadPose(std::span<const float> values, ChannelLayout layout, EulerOrder order, std::span<Quat> rotations,
                    Vec3& root_position);

}  // namespace animera::axis
