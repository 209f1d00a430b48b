// SPDX-License-Identifier: MIT
//
// A character's skeleton, from what its datagrams have said: the segments it streams (its layout),
// which pose datagrams (MVN's axes or Unity's), the length unit, and its T-pose.
//
// A body's joints are its segments (rig/xsens_skeleton.h), every rest rotation identity (MVN's T-pose
// has every segment at identity), each offset the T-pose origin less its parent's (the root's: its
// origin), tips from the T-pose's points. A segment the T-pose did not place, and every segment until
// a T-pose arrives, keeps the built-in character's T-pose (XsensSkeleton, or XsensSkeletonWithFingers
// with gloves) in the stream's unit; so does a tip no point has given. An object is one joint,
// "Object", at the origin.
// Unity poses have the same skeleton in Unity's axes (Y up, facing +Z, left-handed).
#pragma once

#include "base/result.h"
#include "protocols/xsens/character_info.h"
#include "protocols/xsens/pose.h"
#include "rig/skeleton.h"

namespace animera::xsens {

struct Model {
  Layout layout;
  bool unity = false;              // poses of type 05
  double units_per_meter = 1.0;    // 1: metres; 100: centimetres

  friend bool operator==(const Model&, const Model&) = default;
};

// The axes of a model's poses.
AxisConvention ModelAxes(const Model& model);

// The skeleton; fails (naming `where`) when the T-pose's origins make none (offsets beyond kMaxCoordinate).
Result<Skeleton> BuildSkeleton(const Model& model, const TPose& tpose, const std::string& where);

}  // namespace animera::xsens
