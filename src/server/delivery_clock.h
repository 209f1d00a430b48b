// SPDX-License-Identifier: MIT
//
// The clock of clock deliveries (timing/delivery.h): a timerfd armed a little before the engine's next
// deadline (timing/wake_margin.h: how early follows how late the wakes have been), then a spin to the
// deadline during which the loop keeps reading its sockets, so ticks leave on time without a core
// spinning between them.
#pragma once

#include <cstdint>
#include <functional>

#include "base/result.h"
#include "timing/wake_margin.h"

namespace animera::server {

class DeliveryClock {
 public:
  static Result<DeliveryClock> Create();
  DeliveryClock(DeliveryClock&& other) noexcept;
  DeliveryClock& operator=(DeliveryClock&&) = delete;
  ~DeliveryClock();

  int fd() const { return fd_; }
  // What it is armed for (CLOCK_MONOTONIC ns); 0: disarmed.
  uint64_t deadline() const { return deadline_ns_; }
  // Arms for `deadline_ns` (0 disarms); a deadline already armed for is left alone.
  void Arm(uint64_t deadline_ns);
  // The timer fired (`timer`: its descriptor was readable; else a busy loop is looking): when the
  // deadline is within the margin, spins to it calling `serve` (which may re-arm: the spin then ends)
  // and returns the time to tick at, disarmed; else 0.
  uint64_t Due(bool timer, const std::function<void()>& serve);

 private:
  explicit DeliveryClock(int fd) : fd_(fd) {}

  int fd_ = -1;
  uint64_t deadline_ns_ = 0;  // what fd_ is armed for; 0: disarmed
  uint64_t wake_ns_ = 0;      // when it is armed to fire
  uint64_t margin_ns_ = 0;    // how long before deadline_ns_ (the wake margin, within its spin share)
  uint64_t last_tick_ns_ = 0; // the deadline ticked last
  timing::WakeMargin margin_;
};

}  // namespace animera::server
