// SPDX-License-Identifier: MIT
#include "tools/pacer.h"

#include <time.h>

#include <cstdio>
#include <string>

#include "net/udp_socket.h"

namespace animera::tools {

uint64_t Pacer::WaitUntil(uint64_t deadline_ns) const {
  uint64_t now = net::MonotonicNowNs();
  if (deadline_ns > now + spin_ns_) {
    const uint64_t wake = deadline_ns - spin_ns_;
    timespec t{static_cast<time_t>(wake / 1'000'000'000), static_cast<long>(wake % 1'000'000'000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr) != 0) {
      // EINTR: sleep again until the same absolute time.
    }
  }
  while ((now = net::MonotonicNowNs()) < deadline_ns) {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();  // eases the spin on the sibling hyper-thread
#endif
  }
  return now;
}

void IntervalError::Record(uint64_t actual_ns, uint64_t intended_ns) {
  if (started_) {
    const int64_t actual = static_cast<int64_t>(actual_ns - last_actual_);
    const int64_t intended = static_cast<int64_t>(intended_ns - last_intended_);
    error_.Record(static_cast<uint64_t>(actual > intended ? actual - intended : intended - actual));
  }
  started_ = true;
  last_actual_ = actual_ns;
  last_intended_ = intended_ns;
}

std::string IntervalError::Format() const {
  char text[160];
  std::snprintf(text, sizeof text, "interval error p50 %.1fus p99 %.1fus max %.1fus over %llu intervals",
                static_cast<double>(error_.Percentile(0.5)) / 1e3, static_cast<double>(error_.Percentile(0.99)) / 1e3,
                static_cast<double>(error_.max()) / 1e3, static_cast<unsigned long long>(error_.count()));
  return text;
}

}  // namespace animera::tools
