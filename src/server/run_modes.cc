// SPDX-License-Identifier: MIT
#include "server/run_modes.h"

namespace animera::server {

Status BlockingMode::Start(std::span<const std::unique_ptr<ListeningSocket>> sockets) {
  std::vector<int> watched;
  std::vector<net::Endpoint> targets;
  for (const auto& s : sockets) {
    if (s->subscribers) {
      watched.push_back(s->socket.fd());
    } else {
      s->wake_target = targets.size();
      targets.push_back(s->local);
    }
  }
  Result<std::unique_ptr<FastPathWaker>> w = FastPathWaker::Start(watched, targets);
  if (!w) return w.error();
  waker_ = std::move(*w);
  return Ok{};
}

void BlockingMode::Saw(ListeningSocket& s, size_t datagrams) {
  if (&s == streak_socket_) {
    streak_frames_ += datagrams;
    return;
  }
  if (streak_socket_ != nullptr) other_source_active_ = true;
  streak_socket_ = &s;
  streak_frames_ = datagrams;
}

bool BlockingMode::IsWake(const net::Endpoint& sender) {
  if (!waker_ || !waker_->IsWake(sender)) return false;
  woken_ = true;  // control traffic is waiting
  wakes_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

void BlockingMode::Run(LoopDriver& loop) {
  // The event loop waits in epoll for anything, then reads the socket: two system calls to get a frame
  // where a plain receive needs one. So while every frame arrives on one source socket, the loop waits
  // in that socket's recvmmsg instead (MSG_WAITFORONE: one call waits and receives) with a 1 ms receive
  // timeout, and runs libuv without waiting about once a millisecond for everything else (the other
  // sockets, timers, signals, finished retarget builds, Stop). The kernel rounds that timeout up to its
  // tick, so control traffic would wait up to a frame interval: the waker ends the wait as soon as a
  // subscriber socket has something. A frame on another source socket, or 100 ms without frames,
  // returns to epoll.
  constexpr uint64_t kSlice = 1'000'000;
  constexpr uint64_t kStreak = 32;  // frames on one socket before the fast path is taken
  constexpr int kIdleSlices = 100;
  ListeningSocket* fast = nullptr;
  int idle = 0;
  uint64_t last_loop = 0;
  auto leave = [&] {
    // Back to non-blocking for the event loop's reads; should that fail the socket stays blocking with
    // a 1 ms timeout, which bounds any read to that.
    if (Status s = fast->socket.SetBlocking(false); !s) loop.Log(s.message());
    if (waker_) waker_->Disarm();
    fast = nullptr;
  };
  while (!loop.stopping()) {
    if (fast == nullptr) {
      loop.RunEvents(true);
      if (streak_socket_ != nullptr && streak_frames_ >= kStreak && !other_source_active_ && !loop.stopping() &&
          loop.clock_deadline() == 0) {
        ListeningSocket* streak = streak_socket_;
        if (streak->socket.SetReceiveTimeout(kSlice) && streak->socket.SetBlocking(true)) {
          fast = streak;
          if (waker_) waker_->Arm(fast->wake_target);
          entries_.fetch_add(1, std::memory_order_relaxed);
          idle = 0;
          last_loop = net::MonotonicNowNs();
        }
      }
      other_source_active_ = false;
      continue;
    }
    const int n = fast->socket.ReceiveWaiting(loop.batch());
    if (n > 0) {
      loop.Handle(*fast, n);
      idle = 0;
    } else {
      ++idle;
    }
    const uint64_t now = net::MonotonicNowNs();
    if (n <= 0 || woken_ || now - last_loop >= kSlice) {
      loop.RunEvents(false);
      last_loop = now;
      if (waker_ && woken_) waker_->Arm(fast->wake_target);  // the subscriber sockets were read: watch again
      woken_ = false;
    }
    if (idle >= kIdleSlices || other_source_active_ || loop.stopping() || loop.clock_deadline() != 0) {
      leave();
      streak_frames_ = 0;
      other_source_active_ = false;
    }
  }
  if (fast != nullptr) leave();
}

void RunBusy(LoopDriver& loop, std::span<const std::unique_ptr<ListeningSocket>> sockets) {
  // The latency mode: no epoll on the frame path. The source sockets are read in a spin; the subscriber
  // sockets, whose traffic is control, every 50 us, so a frame is not kept waiting behind their empty
  // reads; libuv runs without waiting about once a millisecond for timers, signals, finished retarget
  // builds and Stop().
  uint64_t next_loop = 0, next_control = 0;
  while (!loop.stopping()) {
    for (const auto& s : sockets) {
      if (!s->subscribers) loop.Drain(*s);
    }
    const uint64_t now = net::MonotonicNowNs();
    if (loop.clock_deadline() != 0 && now >= loop.clock_deadline()) loop.RunClock();
    if (now >= next_control) {
      for (const auto& s : sockets) {
        if (s->subscribers) loop.Drain(*s);
      }
      next_control = now + 50'000;
    }
    if (now >= next_loop) {
      loop.RunEvents(false);
      next_loop = now + 1'000'000;
    }
  }
}

}  // namespace animera::server
