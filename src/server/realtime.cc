// SPDX-License-Identifier: MIT
#include "server/realtime.h"

#include <cstring>

namespace animera::server {

RealtimeScope::RealtimeScope(uv_loop_t* uv, uv_work_t& pool_start, int priority, const std::function<void(const std::string&)>& log) {
  if (priority <= 0) return;
  uv_queue_work(uv, &pool_start, [](uv_work_t*) {}, nullptr);  // starts the pool at the old policy
  if (pthread_getschedparam(pthread_self(), &policy_, &param_) != 0) return;
  sched_param raised{};
  raised.sched_priority = priority;
  if (const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &raised); e != 0) {
    log("real-time priority " + std::to_string(priority) + " refused (" + std::strerror(e) +
        "; it needs CAP_SYS_NICE or an RLIMIT_RTPRIO of at least that): the loop runs at its usual priority");
    return;
  }
  raised_ = true;
}

RealtimeScope::~RealtimeScope() {
  if (raised_) pthread_setschedparam(pthread_self(), policy_, &param_);
}

}  // namespace animera::server
