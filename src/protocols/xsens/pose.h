// SPDX-License-Identifier: MIT
//
// A pose sample's items read into joints. Items are 32 bytes: an i32 segment id, a position and a
// quaternion (w, x, y, z), big-endian.
//
// Quaternion poses (type 02): every segment's global position and rotation in MVN's axes. Items come
// in id order: the 23 body segments (ids 1-23), the props (24 to 23 + props), the left hand's and the
// right hand's finger segments (the next 40), missing ones skipped; the header's counts say how many
// of each (MVN 2019 on; before, they are 0 and the sample is the body and maybe 40 finger segments).
// A character's joints are its body and finger segments in that order; props are skipped (the stream
// does not say what holds them). A one-segment sample is an object MVN tracks as a character of its
// own: one joint.
//
// Unity poses (type 05): the 23 body segments in Unity's order (XsensUnitySegmentOrder, ids = index +
// 1), in Unity's axes (Y up, left-handed); the Pelvis global, every other segment's rotation local to
// its parent and its position relative to it. No props, no fingers.
//
// Allocation-free; nothing is written to the outputs' joints a sample does not carry.
#pragma once

#include <cstdint>
#include <span>

#include "math/quat.h"
#include "protocols/drop_reason.h"
#include "protocols/xsens/wire.h"

namespace animera::xsens {

// The most items a sample holds: 23 body segments, 4 props and 40 finger segments.
inline constexpr size_t kMaxItems = 67;
// The most joints a character has: its body and finger segments.
inline constexpr size_t kMaxCharacterJoints = 63;

struct Layout {
  bool object = false;   // one segment, not a body
  bool fingers = false;  // a body with the 40 finger segments
  uint8_t props = 0;     // items after the body that are not joints

  size_t joints() const { return object ? 1 : fingers ? kMaxCharacterJoints : 23; }
  friend bool operator==(const Layout&, const Layout&) = default;
};

// The layout of a quaternion sample of `items` items whose first datagram has header `first`: kNone,
// kXsensSegments (counts other than MVN's: a body of other than 23, props over 4, fingers other than
// 0 or 40) or kJointCountMismatch (items other than the counts add up to).
DropReason QuaternionLayout(const Header& first, size_t items, Layout& layout);
// What a datagram's header counts say the character is, where they say it (MVN 2019 on): false when
// they are 0 or not MVN's.
bool HeaderLayout(const Header& header, Layout& layout);

// A quaternion sample into each joint's global rotation (normalised) and position. kNone,
// kXsensSegments (an id repeated or outside the layout), kNonFinite, kNotNormalized.
DropReason ReadQuaternionPose(std::span<const uint8_t> items, size_t count, const Layout& layout, std::span<Quat> world,
                              std::span<Vec3> position);
// A Unity sample (23 items) into each body joint's local rotation and position (the Pelvis' global,
// the others' relative to the parent). kNone, kJointCountMismatch, kXsensSegments, kNonFinite,
// kNotNormalized.
DropReason ReadUnityPose(std::span<const uint8_t> items, size_t count, std::span<Quat> local, std::span<Vec3> position);

// Local rotations from global ones: each joint's rotation relative to its parent's (the root's is its
// own), parents as the layout's segments have them.
void LocalRotations(const Layout& layout, std::span<const Quat> world, std::span<Quat> local);

// The length of the spine, Pelvis to Head through each segment between, from global positions or
// from positions relative to the parent. A body's is about 0.7 m: far beyond 5 it is in centimetres.
float SpineFromGlobal(std::span<const Vec3> position);
float SpineFromRelative(std::span<const Vec3> position);
inline constexpr float kCentimetreSpine = 5.0f;

}  // namespace animera::xsens
