// SPDX-License-Identifier: MIT
//
// A BVH joint's channels: their names, and how they land in a frame line (an Euler order over the
// rotation channels, and which value replaces each OFFSET component). Shared by the reader (io/bvh.cc)
// and the writer (io/bvh_writer.cc).
#pragma once

#include <array>
#include <string_view>
#include <vector>

#include "io/bvh.h"
#include "math/euler.h"

namespace animera {

inline constexpr std::array<std::string_view, 6> kChannelNames = {"Xposition", "Yposition", "Zposition",
                                                                  "Xrotation", "Yrotation", "Zrotation"};

inline bool IsRotation(Channel c) { return c >= Channel::kXrotation; }
inline int AxisOf(Channel c) { return static_cast<int>(c) % 3; }

// The rotation as an Euler order over the listed rotation axes (padded with the unlisted ones at angle
// 0, so fewer than three channels compose only those listed), and which value, if any, replaces each
// OFFSET component.
struct ChannelLayout {
  EulerOrder order;
  std::array<int, 3> rotation_value{-1, -1, -1};  // value index for order.axes[i], -1: angle 0
  std::array<int, 3> position_value{-1, -1, -1};  // value index for X, Y, Z position, -1: OFFSET
};

// The layout of `channels` whose first value is the frame line's value `first_value`.
ChannelLayout MakeLayout(const std::vector<Channel>& channels, int first_value);

}  // namespace animera
