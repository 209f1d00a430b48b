// SPDX-License-Identifier: MIT
//
// The least delay from capture to receive over a source's recent frames, where its datagrams say when
// they were sent on a clock ours agrees with (the same host, or hosts disciplined by NTP or PTP).
//
// A ClockMapping pins the source's clock to the earliest arrivals, so the delay every frame shares is
// invisible to it; this floor is that shared delay, which `predict auto` adds to a pose's age. The lower
// envelope, like the mapping's: queueing only ever adds delay. Fixed storage: no allocation.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace animera::timing {

class TransitFloor {
 public:
  static constexpr size_t kWindow = 64;  // frames: about a second of a 60 Hz source

  // One frame's capture-to-receive delay in nanoseconds; negative: not measured (not counted).
  void Observe(int64_t transit_ns);
  void Restart() { count_ = 0; }
  // The least delay over the last kWindow measured frames; 0 when none was measured.
  int64_t floor_ns() const { return count_ == 0 ? 0 : floor_; }

 private:
  std::array<int64_t, kWindow> recent_{};
  size_t count_ = 0, next_ = 0;
  int64_t floor_ = 0;
};

}  // namespace animera::timing
