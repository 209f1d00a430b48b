// SPDX-License-Identifier: MIT
//
// The native skeleton description (.skel): what BVH cannot say, chiefly rest local rotations (Maya's
// joint orient), plus the axis convention. Line-oriented text, '#' comments, documented in
// docs/formats.md:
//
//   animera-skeleton 1
//   name HumanIK
//   axes up=y,forward=z,hand=right,unit=cm
//   joint Hips      -      offset 0 95 0   orient 0 0 90
//   joint LeftUpLeg Hips   offset -6 -9 0  rotation 0 0 1 0   end 0 0 5
//
// Each joint line: name, parent name ('-' for the root), then keyed fields in any order:
// `offset X Y Z` (required, in the parent's frame), `orient RX RY RZ` (degrees, Maya's jointOrient,
// applied X first, i.e. R = Rz*Ry*Rx) or `rotation X Y Z W` (a quaternion), `end X Y Z` (an end site),
// `channels ORDER` (the Euler order for BVH output, e.g. ZXY). Parents come before children.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"
#include "math/euler.h"
#include "rig/skeleton.h"

namespace animera {

struct SkeletonFile {
  Skeleton skeleton;
  std::vector<EulerOrder> channel_orders;  // per joint; ZXY where the file does not say
};

Result<SkeletonFile> ParseSkeletonFile(std::string_view text, const std::string& where);
Result<SkeletonFile> LoadSkeletonFile(const std::string& path);
std::string FormatSkeletonFile(const Skeleton& skeleton);

}  // namespace animera
