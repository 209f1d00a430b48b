// SPDX-License-Identifier: MIT
#include "server/delivery_clock.h"

#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string>

#include "net/udp_socket.h"

namespace animera::server {

Result<DeliveryClock> DeliveryClock::Create() {
  const int fd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (fd < 0) return MakeError(std::string("clock timer: ") + std::strerror(errno));
  return DeliveryClock(fd);
}

DeliveryClock::DeliveryClock(DeliveryClock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      deadline_ns_(other.deadline_ns_),
      wake_ns_(other.wake_ns_),
      margin_ns_(other.margin_ns_),
      last_tick_ns_(other.last_tick_ns_),
      margin_(other.margin_) {}

DeliveryClock::~DeliveryClock() {
  if (fd_ >= 0) close(fd_);
}

void DeliveryClock::Arm(uint64_t deadline) {
  if (deadline == deadline_ns_) return;
  deadline_ns_ = deadline;
  itimerspec when{};
  if (deadline != 0) {
    const uint64_t gap = last_tick_ns_ != 0 && deadline > last_tick_ns_ ? deadline - last_tick_ns_ : UINT64_MAX;
    margin_ns_ = margin_.MarginBefore(gap);
    const uint64_t wake = deadline > margin_ns_ ? deadline - margin_ns_ : 1;
    when.it_value.tv_sec = static_cast<time_t>(wake / 1'000'000'000);
    when.it_value.tv_nsec = static_cast<long>(wake % 1'000'000'000);
    wake_ns_ = std::max(wake, net::MonotonicNowNs());  // armed late, it fires at once: not a late wake
  }
  timerfd_settime(fd_, TFD_TIMER_ABSTIME, &when, nullptr);  // a time past fires at once; zero disarms
}

uint64_t DeliveryClock::Due(bool timer, const std::function<void()>& serve) {
  uint64_t expirations = 0;
  while (read(fd_, &expirations, sizeof expirations) > 0) {
  }
  uint64_t now = net::MonotonicNowNs();
  // Armed for a later deadline since it fired: not yet.
  if (deadline_ns_ == 0 || now + margin_ns_ < deadline_ns_) return 0;
  if (timer) margin_.Woke(wake_ns_, now);  // a busy loop sees the deadline, not the timer's wake
  // The rest of the margin is spent serving the sockets, so frames do not wait behind the spin.
  while (now < deadline_ns_) {
    if (serve) serve();
    now = net::MonotonicNowNs();
    // What was served may have ended the output due (its stream gone) and re-armed for a later one.
    if (deadline_ns_ == 0 || now + margin_ns_ < deadline_ns_) return 0;
  }
  last_tick_ns_ = deadline_ns_;
  deadline_ns_ = 0;  // re-armed after the tick is sent
  return now;
}

}  // namespace animera::server
