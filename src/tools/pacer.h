// SPDX-License-Identifier: MIT
//
// Accurate waits on CLOCK_MONOTONIC for senders that must keep a frame rate (play, replay, the latency
// benchmark): sleep until shortly before the deadline, then spin the rest. The sleep keeps a core free;
// the spin removes the scheduler's wake-up jitter (tens of microseconds) from the send times.
#pragma once

#include <cstdint>
#include <string>

#include "base/latency_histogram.h"

namespace animera::tools {

class Pacer {
 public:
  // `spin_ns`: how long before each deadline to stop sleeping and start spinning.
  explicit Pacer(uint64_t spin_ns = 200'000) : spin_ns_(spin_ns) {}

  // Returns once CLOCK_MONOTONIC has reached `deadline_ns`, with the time it read then. A deadline in
  // the past returns at once.
  uint64_t WaitUntil(uint64_t deadline_ns) const;

 private:
  uint64_t spin_ns_;
};

// How far actual send intervals strayed from the intended ones: |actual - intended| per interval.
class IntervalError {
 public:
  // Call with each send time and the time it was meant for; the first call only sets the reference.
  void Record(uint64_t actual_ns, uint64_t intended_ns);
  const LatencyHistogram& histogram() const { return error_; }
  // "interval error p50 1.2us p99 8.0us max 40us over 1000 intervals"
  std::string Format() const;

 private:
  bool started_ = false;
  uint64_t last_actual_ = 0, last_intended_ = 0;
  LatencyHistogram error_;
};

}  // namespace animera::tools
