// SPDX-License-Identifier: MIT
//
// The loop thread at real-time priority (SCHED_FIFO) for one run, restored after, so a wake-up
// preempts ordinary threads at once instead of after the scheduler's granularity. Threads inherit their
// creator's policy, so libuv's worker pool (the retarget builds) is started first, at the old policy.
#pragma once

#include <pthread.h>
#include <sched.h>
#include <uv.h>

#include <functional>
#include <string>

namespace animera::server {

class RealtimeScope {
 public:
  // `priority` 0: nothing. Refused by the system (no CAP_SYS_NICE, RLIMIT_RTPRIO too low): `log` says so
  // and the thread keeps its policy.
  // `pool_start` (a no-op work request that starts the pool) must outlive the loop's run.
  RealtimeScope(uv_loop_t* uv, uv_work_t& pool_start, int priority, const std::function<void(const std::string&)>& log);
  ~RealtimeScope();
  RealtimeScope(const RealtimeScope&) = delete;
  RealtimeScope& operator=(const RealtimeScope&) = delete;

 private:
  bool raised_ = false;
  int policy_ = SCHED_OTHER;
  sched_param param_{};
};

}  // namespace animera::server
