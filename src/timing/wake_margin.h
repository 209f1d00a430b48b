// SPDX-License-Identifier: MIT
//
// How early to wake before a clock deadline. A sleeping thread wakes late by the scheduler's wake-up
// latency: tens of microseconds on an idle machine, hundreds or a few milliseconds in a virtual machine
// whose host is busy, and such late wakes come in spells. The loop wakes `margin()` before a deadline
// and spins (serving its sockets) the rest, so a late wake still lands before the deadline. The margin
// follows the recent worst lateness: each wake is reported, the worst decays by `decay` per wake
// (0.995: half-life about 140 wakes, 1.5 s at 90 Hz), and the margin is 1.5 times it plus
// `headroom_ns`, never below `min_ns` nor above `max_ns`. The price is the spin: margin x rate of a
// core (1 ms at 90 Hz: 9 %). So that many or fast clocks cannot make it a core, the margin before a
// deadline is at most `spin_share` of the time since the deadline before it (a quarter: 250 us at
// 1000 Hz); a wake later than that then ticks late, and the spin stays a quarter of a core at most.
#pragma once

#include <cstdint>

namespace animera::timing {

struct WakeMarginOptions {
  uint64_t min_ns = 200'000;
  uint64_t max_ns = 2'000'000;
  uint64_t headroom_ns = 50'000;
  double decay = 0.995;
  double spin_share = 0.25;
};

class WakeMargin {
 public:
  explicit WakeMargin(WakeMarginOptions options = {}) : options_(options), margin_ns_(options.min_ns) {}

  uint64_t margin() const { return margin_ns_; }
  // The margin before a deadline `gap_ns` after the one before it.
  uint64_t MarginBefore(uint64_t gap_ns) const;
  // A wake planned for `planned_ns` came at `woke_ns` (same clock).
  void Woke(uint64_t planned_ns, uint64_t woke_ns);

 private:
  WakeMarginOptions options_;
  double worst_late_ns_ = 0;
  uint64_t margin_ns_;
};

}  // namespace animera::timing
