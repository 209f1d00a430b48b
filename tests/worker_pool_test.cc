// SPDX-License-Identifier: MIT
//
// The server's worker pool (server/worker_pool.h): work runs on a worker and its `done` on the loop
// thread, in any number; what is not started when the pool goes never runs; and a real-time loop that
// shares its one core with an ordinary worker gets every result back at once. That last case is why the
// pool exists: with libuv's pool, each result waits there for the kernel's real-time throttling (up to
// 0.95 s), since the loop spins until the preempted worker finishes its send.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <uv.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <future>
#include <thread>

#include "server/worker_pool.h"

namespace animera::server {
namespace {

// A libuv loop on the calling thread. Close() closes every handle, as the server does before its pool
// goes (a pool's handle must be closed before the pool is destroyed).
struct TestLoop {
  uv_loop_t uv{};
  bool closed = false;
  TestLoop() { uv_loop_init(&uv); }
  ~TestLoop() { Close(); }
  void Close() {
    if (closed) return;
    closed = true;
    uv_walk(&uv, [](uv_handle_t* h, void*) { if (!uv_is_closing(h)) uv_close(h, nullptr); }, nullptr);
    uv_run(&uv, UV_RUN_DEFAULT);
    uv_loop_close(&uv);
  }
  // Runs the loop until `done()` or `seconds` pass; whether done() held.
  template <class Done>
  bool RunUntil(Done done, double seconds) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!done() && std::chrono::steady_clock::now() < until) {
      uv_timer_t timeout{};
      uv_timer_init(&uv, &timeout);
      uv_timer_start(&timeout, [](uv_timer_t*) {}, 10, 0);  // the loop waits at most 10 ms at a time
      uv_run(&uv, UV_RUN_ONCE);
      uv_close(reinterpret_cast<uv_handle_t*>(&timeout), nullptr);
      uv_run(&uv, UV_RUN_NOWAIT);
    }
    return done();
  }
};

TEST(WorkerPool, RunsEachWorkOnAWorkerAndItsDoneOnTheLoopThread) {
  TestLoop loop;
  auto pool = WorkerPool::Start(&loop.uv, 3);
  ASSERT_TRUE(pool) << pool.message();
  const std::thread::id loop_thread = std::this_thread::get_id();
  constexpr int kJobs = 100;
  std::atomic<int> worked{0}, off_loop{0};
  int done = 0, done_on_loop = 0, results = 0;
  for (int i = 0; i < kJobs; ++i) {
    auto value = std::make_shared<int>(0);
    (*pool)->Post(
        [&, value, i] {
          *value = i * i;
          off_loop += std::this_thread::get_id() != loop_thread;
          ++worked;
        },
        [&, value, i] {
          results += *value == i * i;
          done_on_loop += std::this_thread::get_id() == loop_thread;
          ++done;
        });
  }
  ASSERT_TRUE(loop.RunUntil([&] { return done == kJobs; }, 30)) << done << " of " << kJobs << " handed back";
  EXPECT_EQ(worked.load(), kJobs);
  EXPECT_EQ(off_loop.load(), kJobs);
  EXPECT_EQ(done_on_loop, kJobs);
  EXPECT_EQ(results, kJobs);  // each done saw its own work's result
  loop.Close();
}

TEST(WorkerPool, WorkNotStartedWhenThePoolGoesNeverRuns) {
  TestLoop loop;
  auto pool = WorkerPool::Start(&loop.uv, 1);
  ASSERT_TRUE(pool) << pool.message();
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<bool> first_started{false};
  std::atomic<int> later_ran{0};
  int done = 0;
  // The one worker is held in the first work while two more wait behind it.
  (*pool)->Post([&, released] { first_started = true; released.wait(); }, [&] { ++done; });
  for (int i = 0; i < 2; ++i) (*pool)->Post([&] { ++later_ran; }, [&] { ++done; });
  while (!first_started) std::this_thread::yield();
  loop.Close();  // the server's shutdown: the loop's handles closed, then the pool destroyed
  std::thread releaser([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    release.set_value();
  });
  pool->reset();  // returns once the first work has ended and its worker has stopped
  releaser.join();
  EXPECT_EQ(later_ran.load(), 0);
  EXPECT_EQ(done, 0);
}

TEST(WorkerPool, ARealTimeLoopSharingOneCoreWithTheWorkersGetsEveryResultBack) {
  // The loop (this thread) and the workers on one core, the loop at SCHED_FIFO 10 as `serve` runs it.
  cpu_set_t one_core, before;
  CPU_ZERO(&one_core);
  ASSERT_EQ(sched_getaffinity(0, sizeof before, &before), 0);
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &before)) {
      CPU_SET(c, &one_core);
      break;
    }
  }
  ASSERT_EQ(pthread_setaffinity_np(pthread_self(), sizeof one_core, &one_core), 0);
  TestLoop loop;
  auto pool = WorkerPool::Start(&loop.uv, 2);  // started before the raise, as the server does
  ASSERT_TRUE(pool) << pool.message();
  int policy = 0;
  sched_param param{}, raised{};
  ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy, &param), 0);
  raised.sched_priority = 10;
  if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &raised) != 0) {
    pthread_setaffinity_np(pthread_self(), sizeof before, &before);
    GTEST_SKIP() << "SCHED_FIFO refused here (needs CAP_SYS_NICE or RLIMIT_RTPRIO)";
  }
  // One work after another, each posted by the last one's done, as a build that follows a build: with
  // libuv's pool each waits for the throttling (four took 2.0 s here, twenty would take about ten).
  constexpr int kJobs = 20;
  int done = 0;
  std::function<void()> post = [&] {
    (*pool)->Post([] {}, [&] {
      if (++done < kJobs) post();
    });
  };
  post();
  const bool all = loop.RunUntil([&] { return done == kJobs; }, 5);
  pthread_setschedparam(pthread_self(), policy, &param);
  pthread_setaffinity_np(pthread_self(), sizeof before, &before);
  EXPECT_TRUE(all) << done << " of " << kJobs << " results back within 5 s";
  loop.Close();
}

}  // namespace
}  // namespace animera::server
