// SPDX-License-Identifier: MIT
#include "contacts/contact_detector.h"

#include <algorithm>

namespace animera::contacts {

void FloorEstimate::Add(float height) {
  if (frames_++ % kEvery != 0) return;
  samples_[next_] = height;
  next_ = (next_ + 1) % kWindow;
  count_ = std::min(count_ + 1, kWindow);
  // A quantile by selection on a copy: linear in the window, only on the frames that sample.
  std::copy(samples_.begin(), samples_.begin() + count_, scratch_.begin());
  const uint32_t k = count_ / divisor_;
  std::nth_element(scratch_.begin(), scratch_.begin() + k, scratch_.begin() + count_);
  floor_ = scratch_[k];
}

}  // namespace animera::contacts
