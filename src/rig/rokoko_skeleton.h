// SPDX-License-Identifier: MIT
//
// Rokoko Studio's actor: the body joints and fingers its live stream (JSON v3) names, in the order of
// Studio's serializer (docs/suits.md, "Rokoko Studio Live"), with the hierarchy those names and the Unity
// plugin's humanoid mapping imply and the Smartsuit T-pose as the rest pose: each joint's rest rotation is
// r = T_parent^-1 T, T its T-pose world rotation from Rokoko's table, so a frame's world rotations become
// local ones as L = W_parent^-1 W. Unity axes (left-handed, Y up, facing +Z, metres): the actor's left
// side is -X. Offsets are a plausible adult's, 1.75 m tall, the hip joint at 0.95 m: every bone's local
// -Y points along it, as the T-pose table has it. The toe ends and finger tips Studio streams are end
// sites, not joints; so is the head's top. It is the built-in character "rokoko" (io/formats.h): what
// `play --as rokoko` streams and the skeleton every Rokoko actor is announced with (scaled to the
// actor's dimensions).
#pragma once

#include <span>
#include <string_view>

#include "rig/name_families.h"
#include "rig/skeleton.h"

namespace animera {

inline constexpr AxisConvention kRokokoAxes = kUnityAxes;

// Joints, parents first: the body (hip, spine, chest, neck, head, then each arm and each leg, left
// first: kRokokoBodyJoints of them), then the left hand's fingers and the right's (thumb, index,
// middle, ring, little; Proximal, Medial, Distal: kRokokoHandJoints per hand).
inline constexpr size_t kRokokoBodyJoints = 21;
inline constexpr size_t kRokokoHandJoints = 15;
inline constexpr size_t kRokokoJoints = kRokokoBodyJoints + 2 * kRokokoHandJoints;
inline constexpr size_t kRokokoLeftHandFirst = kRokokoBodyJoints;
inline constexpr size_t kRokokoRightHandFirst = kRokokoBodyJoints + kRokokoHandJoints;

// Built once, on first use (thread-safe); named "rokoko".
const Skeleton& RokokoSkeleton();
// The joints' humanoid roles. Studio's chest, the shoulders' parent, is the chest, as CMU's Spine1 is
// (Rokoko's Unity plugin drives Unity's UpperChest with it); no joint is the upper chest.
std::span<const FamilyJoint> RokokoFamily();

}  // namespace animera
