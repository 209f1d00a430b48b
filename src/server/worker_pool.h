// SPDX-License-Identifier: MIT
//
// Threads that run work off the loop (retarget builds, configuration reloads) and hand each result back
// to the loop thread, and a wake-up any thread may send the loop. Not libuv's pool and uv_async_t: in
// libuv 1.44 the loop thread, woken by an async send, spins (yielding) until the sender has finished
// its send. A SCHED_FIFO loop (server/realtime.h) that wakes into that window keeps an ordinary sender
// off its core, since yielding only lets threads of its own priority run; when every core is so held
// (two servers on two cores), nothing ends the spin but the kernel's real-time throttling, 0.95 s of
// each second. Here a sender makes one write to an eventfd and the loop reads it: nothing waits on
// another thread.
#pragma once

#include <uv.h>

#include <algorithm>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "base/result.h"

namespace animera::server {

// An eventfd watched by the loop: Notify() from any thread runs `on_wake` on the loop thread, once for
// any number of notifications since the last run.
class LoopWake {
 public:
  static Result<std::unique_ptr<LoopWake>> Start(uv_loop_t* uv, std::function<void()> on_wake);
  ~LoopWake();  // the loop's handle must be closed by then (the server closes every handle)
  LoopWake(const LoopWake&) = delete;
  LoopWake& operator=(const LoopWake&) = delete;
  // Thread-safe, never blocks.
  void Notify();

 private:
  LoopWake(int fd, std::function<void()> on_wake) : fd_(fd), on_wake_(std::move(on_wake)) {}
  int fd_;
  std::function<void()> on_wake_;
  uv_poll_t poll_{};
};

// The server's worker count: builds are few and short (milliseconds), a reload takes one at most.
inline size_t ServerWorkerThreads() { return std::clamp<size_t>(std::thread::hardware_concurrency(), 1, 4); }

class WorkerPool {
 public:
  // `threads` workers, started now: they take the calling thread's scheduling policy and priority, so
  // start the pool before the loop raises its own.
  static Result<std::unique_ptr<WorkerPool>> Start(uv_loop_t* uv, size_t threads);
  // Joins the workers once their current work ends; work not started and results not yet handed back
  // are dropped (their `done` never runs).
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // `work` runs on a worker, then `done` on the loop thread. Called on the loop thread.
  void Post(std::function<void()> work, std::function<void()> done);

 private:
  struct Job {
    std::function<void()> work, done;
  };
  WorkerPool() = default;
  void Work();
  void HandBack();

  std::unique_ptr<LoopWake> wake_;
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<Job> queued_;              // guarded by mutex_
  std::vector<std::function<void()>> finished_;  // `done`s of finished work; guarded by mutex_
  bool stopping_ = false;               // guarded by mutex_
  std::vector<std::thread> threads_;
};

}  // namespace animera::server
