// SPDX-License-Identifier: MIT
#include "io/bvh_channels.h"

namespace animera {

ChannelLayout MakeLayout(const std::vector<Channel>& channels, int first_value) {
  ChannelLayout layout;
  std::array<bool, 3> used{};
  int rotations = 0;
  for (size_t i = 0; i < channels.size(); ++i) {
    const int value = first_value + static_cast<int>(i);
    const int axis = AxisOf(channels[i]);
    if (IsRotation(channels[i])) {
      layout.order.axes[rotations] = axis;
      layout.rotation_value[rotations] = value;
      used[axis] = true;
      ++rotations;
    } else {
      layout.position_value[axis] = value;
    }
  }
  for (int axis = 0; axis < 3; ++axis) {
    if (!used[axis]) layout.order.axes[rotations++] = axis;
  }
  return layout;
}

}  // namespace animera
