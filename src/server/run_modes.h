// SPDX-License-Identifier: MIT
//
// How the loop waits. Blocking (the default): in epoll for anything, or, while every frame arrives on
// one source socket, in that socket's own recvmmsg (one system call to wait and receive instead of
// two), the fast path, whose wait the waker (fast_path_waker.h) ends for control traffic. Busy
// (--busy-poll): spinning on the source sockets, a core for microseconds.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "net/udp_socket.h"
#include "server/fast_path_waker.h"
#include "server/sockets.h"

namespace animera::server {

// What the run modes drive: implemented by the loop.
class LoopDriver {
 public:
  virtual bool stopping() const = 0;
  // One pass of the event loop (timers, signals, finished builds, the sockets it polls): waiting for an
  // event, or not.
  virtual void RunEvents(bool wait) = 0;
  // Reads the socket until it is drained.
  virtual void Drain(ListeningSocket& socket) = 0;
  // The `received` datagrams a blocking receive on `socket` left in batch().
  virtual void Handle(ListeningSocket& socket, int received) = 0;
  virtual net::ReceiveBatch& batch() = 0;
  // A clock delivery is armed: the loop must wake at its deadlines, which a wait in recvmmsg would not.
  virtual uint64_t clock_deadline() const = 0;
  // The clock's deadline has come (busy mode looks; the blocking loop's timer fires through libuv).
  virtual void RunClock() = 0;
  virtual void Log(const std::string& message) = 0;

 protected:
  ~LoopDriver() = default;
};

class BlockingMode {
 public:
  // Starts the waker for `sockets`; without one (no descriptors left) the receive timeout still bounds
  // a control request's wait; the error says why.
  Status Start(std::span<const std::unique_ptr<ListeningSocket>> sockets);
  void Stop() { waker_.reset(); }
  // Until the driver stops.
  void Run(LoopDriver& loop);

  // Each batch a source socket received, as the loop handles it.
  void Saw(ListeningSocket& socket, size_t datagrams);
  // A datagram from the waker: not anyone's, and dropped unseen (counted).
  bool IsWake(const net::Endpoint& sender);

  // Thread-safe: how often the loop took the fast path, and how often control traffic ended its wait.
  uint64_t entries() const { return entries_.load(std::memory_order_relaxed); }
  uint64_t wakes() const { return wakes_.load(std::memory_order_relaxed); }

 private:
  ListeningSocket* streak_socket_ = nullptr;  // the source socket frames have been arriving on
  uint64_t streak_frames_ = 0;
  bool other_source_active_ = false;  // a frame arrived on another source socket while on the fast path
  bool woken_ = false;                // the last batch held a wake datagram
  std::unique_ptr<FastPathWaker> waker_;
  std::atomic<uint64_t> entries_{0}, wakes_{0};
};

// Busy mode: until the driver stops.
void RunBusy(LoopDriver& loop, std::span<const std::unique_ptr<ListeningSocket>> sockets);

}  // namespace animera::server
