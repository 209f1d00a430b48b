// SPDX-License-Identifier: MIT
//
// The loop thread's priority for one run, raised where the process may and restored after, so a wake-up
// (a frame, a clock delivery) preempts ordinary threads at once instead of after the scheduler's
// granularity. What to do is decided by a pure rule (PlanLoopPriority) on what the system allows
// (ReadPriorityRights), so the rule is tested without privileges. Threads inherit their creator's policy,
// so the server's worker pool (server/worker_pool.h, the retarget builds) is started first, at the old
// policy.
#pragma once

#include <pthread.h>
#include <sched.h>

#include <functional>
#include <string>

namespace animera::server {

// `serve`'s real-time priority when none is given: low among real-time threads (the kernel's own
// threads run at 50 and above), above every ordinary one.
inline constexpr int kDefaultRealtimePriority = 10;
// The nice value the loop takes where real-time priority is not allowed but a lower nice is.
inline constexpr int kLoopNice = -10;

// What the system lets this process do to a thread's priority.
struct PriorityRights {
  bool cap_sys_nice = false;    // CAP_SYS_NICE in the effective set: any policy, priority and nice
  int rtprio_limit = 0;         // RLIMIT_RTPRIO's soft limit, 0..99: SCHED_FIFO up to this priority
  int nice_floor = 0;           // the lowest nice allowed without CAP_SYS_NICE: 20 - RLIMIT_NICE's soft limit
  int nice = 0;                 // the thread's nice value now
  bool fifo_refused = false;    // a SCHED_FIFO request already failed (a cgroup without real-time runtime)
};

// What was asked: `priority` 0 asks nothing; `by_default` when the operator did not ask (then a refusal
// is a note, not a warning).
struct PriorityRequest {
  int priority = 0;
  bool by_default = false;
};

struct PriorityPlan {
  enum class Action { kKeep, kFifo, kNice };
  Action action = Action::kKeep;
  int value = 0;     // kFifo: the SCHED_FIFO priority; kNice: the nice value
  std::string note;  // one line for the log, empty when the request is met as asked
};

// SCHED_FIFO at the priority asked where allowed (CAP_SYS_NICE or RLIMIT_RTPRIO), at RLIMIT_RTPRIO when
// that is lower; else nice kLoopNice (or the lowest RLIMIT_NICE allows) when below the thread's own;
// else nothing. Every outcome short of the request says so in the note.
PriorityPlan PlanLoopPriority(const PriorityRights& rights, const PriorityRequest& request);

// This process's rights for the calling thread.
PriorityRights ReadPriorityRights();

class RealtimeScope {
 public:
  // Applies PlanLoopPriority to the calling thread and logs its note; a SCHED_FIFO request the system
  // refuses anyway is planned again without it.
  RealtimeScope(const PriorityRequest& request, const std::function<void(const std::string&)>& log);
  ~RealtimeScope();
  RealtimeScope(const RealtimeScope&) = delete;
  RealtimeScope& operator=(const RealtimeScope&) = delete;

 private:
  PriorityPlan::Action raised_ = PriorityPlan::Action::kKeep;
  int policy_ = SCHED_OTHER;
  sched_param param_{};
  int nice_ = 0;
};

}  // namespace animera::server
