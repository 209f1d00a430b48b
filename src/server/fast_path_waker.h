// SPDX-License-Identifier: MIT
//
// Keeps control traffic prompt while the loop waits in one ingress socket's blocking receive (the
// blocking mode's fast path, run_modes.h). That receive returns on a frame or on its
// SO_RCVTIMEO, which the kernel rounds up to its tick (4 to 10 ms), so a Subscribe arriving between
// frames of a 120 fps stream would wait up to one frame interval. The waker's thread watches the
// subscriber sockets (epoll, one shot each) and, when one becomes readable, sends an empty datagram from
// a loopback socket of its own to the ingress socket being waited on: the receive returns at once, the
// loop recognises the datagram by its sender and drops it unseen, runs the event loop (which reads the
// subscriber socket) and re-arms.
#pragma once

#include <atomic>
#include <span>
#include <thread>
#include <vector>

#include "base/result.h"
#include "net/endpoint.h"
#include "net/udp_socket.h"

namespace animera::server {

class FastPathWaker {
 public:
  // `watched`: the subscriber sockets' descriptors; `targets`: the ingress sockets' bound addresses (a
  // wildcard is reached through loopback). Fails when a socket or the thread cannot be made.
  static Result<std::unique_ptr<FastPathWaker>> Start(std::span<const int> watched, std::span<const net::Endpoint> targets);
  ~FastPathWaker();

  // The loop waits in ingress socket `target`'s receive now. Re-arms every watched socket; call again
  // after each event-loop pass that read them.
  void Arm(size_t target);
  void Disarm();
  // Whether a datagram came from the waker: the loop drops those.
  bool IsWake(const net::Endpoint& sender) const { return sender == v4_address_ || sender == v6_address_; }
  uint64_t wakes() const { return wakes_.load(std::memory_order_relaxed); }

 private:
  FastPathWaker() = default;
  void Run();

  int epoll_fd_ = -1, stop_fd_ = -1;
  std::vector<int> watched_;
  net::UdpSocket v4_, v6_;  // loopback senders of the wake datagrams, one per family
  net::Endpoint v4_address_, v6_address_;
  std::vector<net::Endpoint> targets_;  // fixed at Start
  std::atomic<bool> armed_{false};
  std::atomic<size_t> target_{0};
  std::atomic<uint64_t> wakes_{0};
  std::thread thread_;
};

}  // namespace animera::server
