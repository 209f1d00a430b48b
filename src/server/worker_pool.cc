// SPDX-License-Identifier: MIT
#include "server/worker_pool.h"

#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>
#include <system_error>

namespace animera::server {

Result<std::unique_ptr<LoopWake>> LoopWake::Start(uv_loop_t* uv, std::function<void()> on_wake) {
  const int fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (fd < 0) return MakeError(std::string("eventfd: ") + std::strerror(errno));
  std::unique_ptr<LoopWake> wake(new LoopWake(fd, std::move(on_wake)));
  if (const int r = uv_poll_init(uv, &wake->poll_, fd); r != 0) {
    ::close(fd);
    wake->fd_ = -1;
    return MakeError(std::string("watching an eventfd: ") + uv_strerror(r));
  }
  wake->poll_.data = wake.get();
  uv_poll_start(&wake->poll_, UV_READABLE, [](uv_poll_t* p, int status, int) {
    if (status < 0) return;
    auto* self = static_cast<LoopWake*>(p->data);
    uint64_t count = 0;
    if (::read(self->fd_, &count, sizeof count) == sizeof count) self->on_wake_();
  });
  return wake;
}

LoopWake::~LoopWake() {
  if (fd_ >= 0) ::close(fd_);
}

void LoopWake::Notify() {
  const uint64_t one = 1;
  // Fails only when the counter is near 2^64 (it is read on every wake) or the fd is closed at exit.
  (void)!::write(fd_, &one, sizeof one);
}

Result<std::unique_ptr<WorkerPool>> WorkerPool::Start(uv_loop_t* uv, size_t threads) {
  std::unique_ptr<WorkerPool> pool(new WorkerPool);
  Result<std::unique_ptr<LoopWake>> wake = LoopWake::Start(uv, [p = pool.get()] { p->HandBack(); });
  if (!wake) return wake.error();
  pool->wake_ = std::move(*wake);
  try {
    for (size_t i = 0; i < threads; ++i) pool->threads_.emplace_back([p = pool.get()] { p->Work(); });
  } catch (const std::system_error& e) {  // the threads already started are joined as the pool goes
    return MakeError(std::string("starting the server's worker threads: ") + e.what());
  }
  return pool;
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  ready_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void WorkerPool::Post(std::function<void()> work, std::function<void()> done) {
  {
    std::lock_guard lock(mutex_);
    queued_.push_back({std::move(work), std::move(done)});
  }
  ready_.notify_one();
}

void WorkerPool::Work() {
  for (;;) {
    Job job;
    {
      std::unique_lock lock(mutex_);
      ready_.wait(lock, [this] { return stopping_ || !queued_.empty(); });
      if (stopping_) return;
      job = std::move(queued_.front());
      queued_.pop_front();
    }
    job.work();
    {
      std::lock_guard lock(mutex_);
      if (stopping_) return;
      finished_.push_back(std::move(job.done));
    }
    wake_->Notify();
  }
}

void WorkerPool::HandBack() {
  std::vector<std::function<void()>> done;
  {
    std::lock_guard lock(mutex_);
    done.swap(finished_);
  }
  for (std::function<void()>& d : done) d();
}

}  // namespace animera::server
