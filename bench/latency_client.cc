// SPDX-License-Identifier: MIT
#include "latency_client.h"

#include <sys/socket.h>

#include <utility>

namespace animera::bench {

Result<LatencyClient> LatencyClient::Open(bool spin) {
  net::SocketOptions options;
  options.nonblocking = spin;
  options.kernel_timestamps = false;
  options.receive_buffer_bytes = 1 << 20;
  Result<net::UdpSocket> socket = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), options);
  if (!socket) return socket.error();
  if (!spin) {
    // The receive returns now and then without an answer, so a lost frame is noticed at its deadline.
    const timeval timeout{0, 100'000};
    setsockopt(socket->fd(), SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  }
  LatencyClient c;
  c.socket_ = std::move(*socket);
  return c;
}

ssize_t LatencyClient::Receive(uint8_t* buffer, size_t capacity, uint64_t deadline_ns) {
  for (;;) {
    const ssize_t n = recv(socket_.fd(), buffer, capacity, 0);
    if (n >= 0) return n;
    if (net::MonotonicNowNs() >= deadline_ns) return -1;
  }
}

void LatencyClient::Drain(uint8_t* buffer, size_t capacity) {
  while (recv(socket_.fd(), buffer, capacity, MSG_DONTWAIT) >= 0) {
  }
}

}  // namespace animera::bench
