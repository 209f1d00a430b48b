// SPDX-License-Identifier: MIT
//
// The rule that decides the loop thread's priority (server/realtime.h), case by case on invented rights,
// so it is tested without privileges; and the rights read back from limits this process sets itself.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>

#include "server/realtime.h"

namespace animera::server {
namespace {

using Action = PriorityPlan::Action;

// No capability, no real-time limit, no nice limit: an ordinary user's shell on most distributions.
PriorityRights Ordinary() {
  PriorityRights rights;
  rights.nice_floor = 20;
  return rights;
}

TEST(LoopPriority, NothingAskedChangesNothingAndSaysNothing) {
  PriorityRights rights = Ordinary();
  rights.cap_sys_nice = true;
  const PriorityPlan plan = PlanLoopPriority(rights, {0, false});
  EXPECT_EQ(plan.action, Action::kKeep);
  EXPECT_TRUE(plan.note.empty());
}

TEST(LoopPriority, CapSysNiceOrAnRtprioLimitAtOrAboveThePriorityRaisesToIt) {
  PriorityRights capable = Ordinary(), limited = Ordinary();
  capable.cap_sys_nice = true;
  limited.rtprio_limit = 10;
  for (const PriorityRights& rights : {capable, limited}) {
    const PriorityPlan plan = PlanLoopPriority(rights, {kDefaultRealtimePriority, true});
    EXPECT_EQ(plan.action, Action::kFifo);
    EXPECT_EQ(plan.value, kDefaultRealtimePriority);
    EXPECT_TRUE(plan.note.empty()) << plan.note;
  }
}

TEST(LoopPriority, AnRtprioLimitBelowThePriorityRaisesToTheLimitAndSaysSo) {
  PriorityRights rights = Ordinary();
  rights.rtprio_limit = 4;
  const PriorityPlan plan = PlanLoopPriority(rights, {10, true});
  EXPECT_EQ(plan.action, Action::kFifo);
  EXPECT_EQ(plan.value, 4);
  EXPECT_NE(plan.note.find("RLIMIT_RTPRIO"), std::string::npos) << plan.note;
  EXPECT_NE(plan.note.find("real-time priority 4"), std::string::npos) << plan.note;
}

TEST(LoopPriority, WithoutRealTimeRightsANiceLimitLowersNice) {
  PriorityRights rights = Ordinary();
  rights.nice_floor = 20 - 40;  // RLIMIT_NICE 40: down to -20, of which the loop takes kLoopNice
  PriorityPlan plan = PlanLoopPriority(rights, {10, true});
  EXPECT_EQ(plan.action, Action::kNice);
  EXPECT_EQ(plan.value, kLoopNice);
  EXPECT_NE(plan.note.find("nice -10"), std::string::npos) << plan.note;

  rights.nice_floor = 20 - 25;  // RLIMIT_NICE 25: no lower than -5
  plan = PlanLoopPriority(rights, {10, true});
  EXPECT_EQ(plan.action, Action::kNice);
  EXPECT_EQ(plan.value, -5);
}

TEST(LoopPriority, ANiceNoLowerThanTheThreadsOwnIsNotTaken) {
  PriorityRights rights = Ordinary();
  rights.nice_floor = 20 - 40;
  rights.nice = -15;
  const PriorityPlan plan = PlanLoopPriority(rights, {10, true});
  EXPECT_EQ(plan.action, Action::kKeep);
  EXPECT_FALSE(plan.note.empty());
}

TEST(LoopPriority, NoRightsAtAllKeepsThePriorityWithOneLineThatSaysWhyAndHow) {
  const PriorityPlan by_default = PlanLoopPriority(Ordinary(), {10, true});
  EXPECT_EQ(by_default.action, Action::kKeep);
  EXPECT_EQ(by_default.note.rfind("note: the loop runs at normal priority", 0), 0u) << by_default.note;
  EXPECT_NE(by_default.note.find("no CAP_SYS_NICE, RLIMIT_RTPRIO 0, RLIMIT_NICE 0"), std::string::npos) << by_default.note;
  EXPECT_NE(by_default.note.find("ulimit -r 10"), std::string::npos) << by_default.note;
  EXPECT_NE(by_default.note.find("--normal-priority"), std::string::npos) << by_default.note;
  EXPECT_EQ(by_default.note.find('\n'), std::string::npos);

  // Asked for by the operator: the warning the command line test looks for, and no flag to suggest.
  const PriorityPlan asked = PlanLoopPriority(Ordinary(), {5, false});
  EXPECT_EQ(asked.action, Action::kKeep);
  EXPECT_EQ(asked.note.rfind("real-time priority 5 refused", 0), 0u) << asked.note;
  EXPECT_EQ(asked.note.find("--normal-priority"), std::string::npos) << asked.note;
}

TEST(LoopPriority, ASchedFifoTheSystemRefusedFallsBackToNice) {
  PriorityRights rights = Ordinary();
  rights.cap_sys_nice = true;  // e.g. root in a cgroup with no real-time runtime
  rights.fifo_refused = true;
  const PriorityPlan plan = PlanLoopPriority(rights, {10, true});
  EXPECT_EQ(plan.action, Action::kNice);
  EXPECT_EQ(plan.value, kLoopNice);
  EXPECT_NE(plan.note.find("refused SCHED_FIFO"), std::string::npos) << plan.note;
}

TEST(LoopPriority, RightsAreReadFromThisProcesssLimits) {
  rlimit old_rtprio{}, old_nice{};
  ASSERT_EQ(getrlimit(RLIMIT_RTPRIO, &old_rtprio), 0);
  ASSERT_EQ(getrlimit(RLIMIT_NICE, &old_nice), 0);
  // Lowering a soft limit needs no privilege.
  rlimit rtprio = old_rtprio, nice = old_nice;
  rtprio.rlim_cur = std::min<rlim_t>(3, old_rtprio.rlim_max);
  nice.rlim_cur = std::min<rlim_t>(7, old_nice.rlim_max);
  ASSERT_EQ(setrlimit(RLIMIT_RTPRIO, &rtprio), 0);
  ASSERT_EQ(setrlimit(RLIMIT_NICE, &nice), 0);
  const PriorityRights rights = ReadPriorityRights();
  setrlimit(RLIMIT_RTPRIO, &old_rtprio);
  setrlimit(RLIMIT_NICE, &old_nice);
  EXPECT_EQ(rights.rtprio_limit, static_cast<int>(rtprio.rlim_cur));
  EXPECT_EQ(rights.nice_floor, 20 - static_cast<int>(nice.rlim_cur));
  EXPECT_EQ(rights.nice, getpriority(PRIO_PROCESS, 0));
}

}  // namespace
}  // namespace animera::server
