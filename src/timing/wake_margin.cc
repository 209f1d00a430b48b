// SPDX-License-Identifier: MIT
#include "timing/wake_margin.h"

#include <algorithm>

namespace animera::timing {

void WakeMargin::Woke(uint64_t planned_ns, uint64_t woke_ns) {
  const double late = woke_ns > planned_ns ? static_cast<double>(woke_ns - planned_ns) : 0.0;
  worst_late_ns_ = std::max(late, worst_late_ns_ * options_.decay);
  const double margin = 1.5 * worst_late_ns_ + static_cast<double>(options_.headroom_ns);
  margin_ns_ = static_cast<uint64_t>(
      std::clamp(margin, static_cast<double>(options_.min_ns), static_cast<double>(options_.max_ns)));
}

uint64_t WakeMargin::MarginBefore(uint64_t gap_ns) const {
  return std::min(margin_ns_, static_cast<uint64_t>(static_cast<double>(gap_ns) * options_.spin_share));
}

}  // namespace animera::timing
