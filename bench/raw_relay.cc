// SPDX-License-Identifier: MIT
#include "raw_relay.h"

#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/socket.h>

#include <cerrno>
#include <cstring>

namespace animera::bench {

Result<std::unique_ptr<RawRelay>> RawRelay::Start(RelayMode mode, size_t reply_bytes,
                                                  std::vector<net::Endpoint> destinations, int cpu) {
  std::unique_ptr<RawRelay> relay(new RawRelay);
  relay->mode_ = mode;
  relay->reply_bytes_ = reply_bytes;
  relay->destinations_ = std::move(destinations);
  net::SocketOptions options;
  options.nonblocking = mode != RelayMode::kBlocking;
  options.kernel_timestamps = false;
  options.receive_buffer_bytes = 4 << 20;
  options.send_buffer_bytes = 4 << 20;
  Result<net::UdpSocket> socket = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), options);
  if (!socket) return socket.error();
  relay->socket_ = std::move(*socket);
  relay->endpoint_ = relay->socket_.LocalEndpoint();
  RawRelay* r = relay.get();
  relay->thread_ = std::thread([r, cpu] {
    if (cpu >= 0 && std::thread::hardware_concurrency() > 1) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(cpu, &set);
      pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    }
    r->Run();
  });
  return relay;
}

RawRelay::~RawRelay() {
  stop_ = true;
  // Wake a blocking receive with a datagram of its own.
  if (Result<net::UdpSocket> poke = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0)); poke) {
    const uint8_t byte = 0;
    poke->SendTo(std::span<const uint8_t>(&byte, 1), endpoint_);
  }
  thread_.join();
}

void RawRelay::Run() {
  std::vector<uint8_t> reply(reply_bytes_, 0x5a);
  if (mode_ == RelayMode::kBatched) {
    net::ReceiveBatch batch(64);  // the server's slot size: both receive every byte of a request
    net::SendBatch out(64 * std::max<size_t>(1, destinations_.size()));
    while (!stop_.load(std::memory_order_relaxed)) {
      const int n = socket_.Receive(batch);
      if (n <= 0) {
        pollfd p{socket_.fd(), POLLIN, 0};
        poll(&p, 1, 10);
        continue;
      }
      received_.fetch_add(static_cast<uint64_t>(n), std::memory_order_relaxed);
      out.Clear();
      for (int i = 0; i < n; ++i) {
        if (destinations_.empty()) {
          out.Add(reply, batch[static_cast<size_t>(i)].sender);
        } else {
          for (const net::Endpoint& d : destinations_) out.Add(reply, d);
        }
      }
      sent_.fetch_add(socket_.Send(out).sent, std::memory_order_relaxed);
    }
    return;
  }
  // The two-call relay: exactly what a hand-written echo does.
  uint8_t in[65536];
  sockaddr_storage from{};
  while (!stop_.load(std::memory_order_relaxed)) {
    socklen_t from_length = sizeof from;
    const ssize_t n = recvfrom(socket_.fd(), in, sizeof in, 0, reinterpret_cast<sockaddr*>(&from), &from_length);
    if (n < 0) continue;  // EAGAIN while busy polling
    received_.fetch_add(1, std::memory_order_relaxed);
    if (destinations_.empty()) {
      if (sendto(socket_.fd(), reply.data(), reply.size(), 0, reinterpret_cast<sockaddr*>(&from), from_length) >= 0) {
        sent_.fetch_add(1, std::memory_order_relaxed);
      }
    } else {
      for (const net::Endpoint& d : destinations_) {
        if (sendto(socket_.fd(), reply.data(), reply.size(), 0, d.sockaddr_ptr(), d.sockaddr_length()) >= 0) {
          sent_.fetch_add(1, std::memory_order_relaxed);
        }
      }
    }
  }
}

}  // namespace animera::bench
