// SPDX-License-Identifier: MIT
//
// Xsens MVN's body model: the 23 segments of MVN's network stream (segment id = index + 1, the
// "MVN real-time network streaming Protocol Specification" Table 1) with the parents of the MVN body
// model (xsens/xsens_mvn_ros2 xsens_model.hpp), and the 40 finger segments MANUS gloves add (Table 2,
// left hand then right, named as xsens_mvn_ros2 names them; their parents are that driver's, not the
// specification's). MVN's axes: Z up, X forward, Y to the actor's left, right-handed, metres. Its T-pose
// has every segment at identity, so each rest rotation is identity and each offset is the difference of
// two segment origins.
//
// The built-in character "xsens" (io/formats.h) is the 23 body segments of an adult 1.80 m tall, the
// pelvis origin (between the hips) 0.93 m up: what `play --as xsens` streams and what an MVN character
// looks like until its own T-pose (a scale datagram) arrives. Its origins lie on a 1/1024 m grid, so
// that offsets summed into origins and origins differenced into offsets are exact in float both ways:
// the skeleton a T-pose datagram of it rebuilds is this one, bit for bit.
#pragma once

#include <span>
#include <string_view>

#include "rig/name_families.h"
#include "rig/skeleton.h"

namespace animera {

inline constexpr AxisConvention kXsensAxes{Axis::kPosZ, Axis::kPosX, Handedness::kRight, 1.0};
inline constexpr size_t kXsensBodySegments = 23;
inline constexpr size_t kXsensFingerSegments = 40;  // both hands
inline constexpr size_t kXsensMaxProps = 4;

// One segment of the model: its name, its parent's index in XsensSegments() (kNoParent for the Pelvis),
// and the name of the point of the T-pose that marks its tip, where one does (MVN's point names, as
// MVNX files spell them; empty for none).
struct XsensSegment {
  std::string_view name;
  int parent = kNoParent;
  std::string_view tip;
};

// The 23 body segments in id order, then the 20 of the left hand and the 20 of the right: Carpus,
// FirstMC, FirstPP, FirstDP, SecondMC, SecondPP, SecondMP, SecondDP, Third..., Fourth..., Fifth...
std::span<const XsensSegment> XsensSegments();
// The body segments in the order of the Unity3D pose datagram (type 05, Table 3), as indexes into
// XsensSegments(): Pelvis, the right leg, the left leg, the spine to T8, the left arm, the right arm,
// Neck, Head.
std::span<const int> XsensUnitySegmentOrder();

// The built-in character: the 23 body segments, joint j is segment index j. Built once (thread-safe).
const Skeleton& XsensSkeleton();
// The same body with the 63 segments of a character wearing gloves, the fingers straight along the arms
// with the palms down: the T-pose a 63-segment stream has until its own arrives.
const Skeleton& XsensSkeletonWithFingers();

// The body segments' humanoid roles: L5 the spine, T12 the chest, T8 (the shoulders' parent) the upper
// chest; L3 has none.
std::span<const FamilyJoint> XsensFamily();

}  // namespace animera
