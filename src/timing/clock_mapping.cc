// SPDX-License-Identifier: MIT
#include "timing/clock_mapping.h"

#include <algorithm>
#include <cmath>

namespace animera::timing {

bool ClockMapping::Observe(int64_t capture_ns, int64_t receive_ns) {
  const int64_t sample = receive_ns - capture_ns;
  if (valid_) {
    // Local time can only go forward; a receive time out of order adds no rise.
    const int64_t elapsed = receive_ns > last_receive_ ? receive_ns - last_receive_ : 0;
    last_receive_ = std::max(last_receive_, receive_ns);
    creep_ += static_cast<double>(elapsed) * options_.follow_ppm * 1e-6;
    const double whole = std::floor(creep_);
    creep_ -= whole;
    offset_ += static_cast<int64_t>(whole);
    const int64_t away = sample - offset_;
    if (away <= options_.restart_ns && away >= -options_.restart_ns) {
      if (sample < offset_) {
        offset_ = sample;
        creep_ = 0;
      }
      return false;
    }
  }
  valid_ = true;
  offset_ = sample;
  last_receive_ = receive_ns;
  creep_ = 0;
  return true;
}

void FramePeriod::Observe(uint64_t sequence, int64_t capture_ns) {
  if (has_last_ && sequence > last_sequence_ && sequence - last_sequence_ <= 8 && capture_ns > last_capture_) {
    const double period = static_cast<double>(capture_ns - last_capture_) / static_cast<double>(sequence - last_sequence_);
    if (period >= 1e5 && period <= 1e9) period_ns_ = period_ns_ > 0 ? period_ns_ + (period - period_ns_) / 8 : period;
  }
  has_last_ = true;
  last_sequence_ = sequence;
  last_capture_ = capture_ns;
}

}  // namespace animera::timing
