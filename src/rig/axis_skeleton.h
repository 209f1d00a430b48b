// SPDX-License-Identifier: MIT
//
// Noitom Axis Neuron's 59 bones in the order its BVH broadcast carries them (the Perception Neuron SDK's
// bone list), with the hierarchy, T-pose offsets and end sites of an Axis Neuron BVH export (the
// assets/test.bvh of sojamo/axis-streamer; tests/data/axis/): BVH axes, Y up, right-handed, the actor
// facing +Z with its left side at +X, centimetres; every rest rotation identity (all channels zero is the
// T-pose the offsets describe). Legs, spine and both shoulders hang from Hips and Spine3; each finger's
// first bone from an "InHand" bone (the metacarpal) under the hand, the thumb's straight from the hand.
// Head, feet and the last bone of each finger end in end sites; there are no toe bones.
// It is the built-in character "axis" (io/formats.h): what `play --as axis` streams and the skeleton an
// Axis stream is announced with unless the listener is given the performer's own BVH.
#pragma once

#include "rig/name_families.h"
#include "rig/skeleton.h"

namespace animera {

inline constexpr size_t kAxisBones = 59;

// Joint j is broadcast bone j. Built once, on first use (thread-safe).
const Skeleton& AxisSkeleton();
// The bones' humanoid roles: Spine the spine, Spine2 the chest, Spine3 (the shoulders' parent) the
// upper chest; Spine1 and the InHand bones have none.
std::span<const FamilyJoint> AxisFamily();

}  // namespace animera
