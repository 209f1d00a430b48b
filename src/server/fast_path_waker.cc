// SPDX-License-Identifier: MIT
#include "server/fast_path_waker.h"

#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>

namespace animera::server {

Result<std::unique_ptr<FastPathWaker>> FastPathWaker::Start(std::span<const int> watched, std::span<const net::Endpoint> targets) {
  std::unique_ptr<FastPathWaker> w(new FastPathWaker);
  for (const net::Endpoint& t : targets) {
    if (!t.is_unspecified()) {
      w->targets_.push_back(t);
    } else {
      w->targets_.push_back(t.is_v6() ? net::Endpoint::LoopbackV6(t.port()) : net::Endpoint::LoopbackV4(t.port()));
    }
  }
  w->epoll_fd_ = epoll_create1(EPOLL_CLOEXEC);
  w->stop_fd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (w->epoll_fd_ < 0 || w->stop_fd_ < 0) return MakeError("fast path waker: " + net::ErrnoText(errno));
  Result<net::UdpSocket> v4 = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), {});
  if (!v4) return MakeError("fast path waker: " + v4.message());
  w->v4_ = std::move(*v4);
  w->v4_address_ = w->v4_.LocalEndpoint();
  // IPv6 only where the machine has it; without a sender of its family, an IPv6 ingress socket's wait
  // is bounded by its receive timeout alone.
  if (Result<net::UdpSocket> v6 = net::UdpSocket::Bind(net::Endpoint::LoopbackV6(0), {}); v6) {
    w->v6_ = std::move(*v6);
    w->v6_address_ = w->v6_.LocalEndpoint();
  }
  epoll_event stop{};
  stop.events = EPOLLIN;
  stop.data.fd = w->stop_fd_;
  if (epoll_ctl(w->epoll_fd_, EPOLL_CTL_ADD, w->stop_fd_, &stop) != 0) return MakeError("fast path waker: " + net::ErrnoText(errno));
  for (int fd : watched) {
    // Added disarmed (one shot with no events yet); Arm enables them.
    epoll_event e{};
    e.events = EPOLLONESHOT;
    e.data.fd = fd;
    if (epoll_ctl(w->epoll_fd_, EPOLL_CTL_ADD, fd, &e) != 0) return MakeError("fast path waker: " + net::ErrnoText(errno));
    w->watched_.push_back(fd);
  }
  FastPathWaker* running = w.get();
  w->thread_ = std::thread([running] { running->Run(); });
  return w;
}

FastPathWaker::~FastPathWaker() {
  if (thread_.joinable()) {
    const uint64_t one = 1;
    if (::write(stop_fd_, &one, sizeof one) < 0) {
      // An eventfd written once cannot be full.
    }
    thread_.join();
  }
  if (epoll_fd_ >= 0) ::close(epoll_fd_);
  if (stop_fd_ >= 0) ::close(stop_fd_);
}

void FastPathWaker::Arm(size_t target) {
  target_.store(target, std::memory_order_relaxed);
  armed_.store(true, std::memory_order_release);
  for (int fd : watched_) {
    epoll_event e{};
    e.events = EPOLLIN | EPOLLONESHOT;
    e.data.fd = fd;
    epoll_ctl(epoll_fd_, EPOLL_CTL_MOD, fd, &e);
  }
}

void FastPathWaker::Disarm() { armed_.store(false, std::memory_order_release); }

void FastPathWaker::Run() {
  epoll_event events[16];
  for (;;) {
    const int n = epoll_wait(epoll_fd_, events, 16, -1);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return;
    bool readable = false;
    for (int i = 0; i < n; ++i) {
      if (events[i].data.fd == stop_fd_) return;
      readable = true;
    }
    if (!readable || !armed_.load(std::memory_order_acquire)) continue;
    const net::Endpoint& to = targets_[target_.load(std::memory_order_relaxed)];
    net::UdpSocket& from = to.is_v6() ? v6_ : v4_;
    if (from.fd() < 0) continue;
    const uint8_t nothing = 0;
    if (from.SendTo(std::span<const uint8_t>(&nothing, 0), to) >= 0) {
      wakes_.fetch_add(1, std::memory_order_relaxed);
    }
  }
}

}  // namespace animera::server
