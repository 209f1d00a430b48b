// SPDX-License-Identifier: MIT
#include "timing/transit_floor.h"

#include <algorithm>

namespace animera::timing {

void TransitFloor::Observe(int64_t transit_ns) {
  if (transit_ns < 0) return;
  recent_[next_] = transit_ns;
  next_ = (next_ + 1) % kWindow;
  count_ = std::min(count_ + 1, kWindow);
  floor_ = *std::min_element(recent_.begin(), recent_.begin() + static_cast<std::ptrdiff_t>(count_));
}

}  // namespace animera::timing
