// SPDX-License-Identifier: MIT
#include "server/realtime.h"

#include <linux/capability.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace animera::server {
namespace {

std::string Limits(const PriorityRights& r) {
  return "no CAP_SYS_NICE, RLIMIT_RTPRIO " + std::to_string(r.rtprio_limit) + ", RLIMIT_NICE " +
         std::to_string(20 - r.nice_floor);
}

int ClampedLimit(int resource, rlim_t ceiling) {
  rlimit limit{};
  if (getrlimit(resource, &limit) != 0) return 0;
  return static_cast<int>(std::min(limit.rlim_cur, ceiling));
}

bool HasCapSysNice() {
  __user_cap_header_struct header{_LINUX_CAPABILITY_VERSION_3, 0};
  __user_cap_data_struct data[_LINUX_CAPABILITY_U32S_3]{};
  if (syscall(SYS_capget, &header, data) != 0) return false;
  return (data[CAP_SYS_NICE / 32].effective & (1u << (CAP_SYS_NICE % 32))) != 0;
}

}  // namespace

PriorityPlan PlanLoopPriority(const PriorityRights& rights, const PriorityRequest& request) {
  PriorityPlan plan;
  if (request.priority <= 0) return plan;
  const std::string asked = "real-time priority " + std::to_string(request.priority);
  if (!rights.fifo_refused) {
    if (rights.cap_sys_nice || rights.rtprio_limit >= request.priority) {
      plan.action = PriorityPlan::Action::kFifo;
      plan.value = request.priority;
      return plan;
    }
    if (rights.rtprio_limit > 0) {
      plan.action = PriorityPlan::Action::kFifo;
      plan.value = rights.rtprio_limit;
      plan.note = asked + " is above RLIMIT_RTPRIO: the loop runs at real-time priority " + std::to_string(plan.value);
      return plan;
    }
  }
  const std::string why = rights.fifo_refused ? "the system refused SCHED_FIFO" : Limits(rights);
  const int nice = std::max(kLoopNice, rights.cap_sys_nice ? -20 : rights.nice_floor);
  const std::string later =
      "so clock deliveries may be late on a busy machine (`ulimit -r " + std::to_string(request.priority) +
      "` or CAP_SYS_NICE allows real-time priority" + (request.by_default ? "; --normal-priority: no attempt)" : ")");
  if (nice < rights.nice) {
    plan.action = PriorityPlan::Action::kNice;
    plan.value = nice;
    plan.note = (request.by_default ? "note: " : "") + asked + " not allowed (" + why + "): the loop runs at nice " +
                std::to_string(nice) + ", " + later;
    return plan;
  }
  plan.note = (request.by_default ? "note: the loop runs at normal priority, this process may not raise it (" + why + "), "
                                  : asked + " refused (" + why + "): the loop runs at its usual priority, ") +
              later;
  return plan;
}

PriorityRights ReadPriorityRights() {
  PriorityRights rights;
  rights.cap_sys_nice = HasCapSysNice();
  rights.rtprio_limit = ClampedLimit(RLIMIT_RTPRIO, 99);
  rights.nice_floor = 20 - ClampedLimit(RLIMIT_NICE, 40);
  errno = 0;
  const int nice = getpriority(PRIO_PROCESS, static_cast<id_t>(gettid()));
  rights.nice = errno == 0 ? nice : 0;
  return rights;
}

RealtimeScope::RealtimeScope(const PriorityRequest& request, const std::function<void(const std::string&)>& log) {
  if (request.priority <= 0) return;
  PriorityRights rights = ReadPriorityRights();
  nice_ = rights.nice;
  PriorityPlan plan = PlanLoopPriority(rights, request);
  if (plan.action == PriorityPlan::Action::kFifo) {
    sched_param raised{};
    raised.sched_priority = plan.value;
    if (pthread_getschedparam(pthread_self(), &policy_, &param_) == 0 &&
        pthread_setschedparam(pthread_self(), SCHED_FIFO, &raised) == 0) {
      raised_ = plan.action;
    } else {
      rights.fifo_refused = true;
      plan = PlanLoopPriority(rights, request);
    }
  }
  if (plan.action == PriorityPlan::Action::kNice) {
    if (setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), plan.value) == 0) {
      raised_ = plan.action;
    } else {
      plan.note = "nice " + std::to_string(plan.value) + " refused (" + std::strerror(errno) +
                  "): the loop runs at its usual priority";
    }
  }
  if (!plan.note.empty()) log(plan.note);
}

RealtimeScope::~RealtimeScope() {
  if (raised_ == PriorityPlan::Action::kFifo) pthread_setschedparam(pthread_self(), policy_, &param_);
  if (raised_ == PriorityPlan::Action::kNice) setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), nice_);
}

}  // namespace animera::server
