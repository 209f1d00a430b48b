// SPDX-License-Identifier: MIT
//
// The latency benchmark's client socket, one per path: it sends a frame and waits for its answer.
// Blocking, with a receive timeout: one system call per answer, like the relay. Or, in busy-poll mode,
// spinning on a non-blocking socket as a latency-sensitive client would; the benchmark's phases then
// keep only two spinners (client, and server or relay) on the machine at a time.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <span>

#include "base/result.h"
#include "net/endpoint.h"
#include "net/udp_socket.h"

namespace animera::bench {

inline constexpr uint64_t kLatencyTimeoutNs = 100'000'000;  // a frame without an answer by then is lost

class LatencyClient {
 public:
  // Bound to 127.0.0.1 on a free port.
  static Result<LatencyClient> Open(bool spin = false);

  int Send(std::span<const uint8_t> bytes, const net::Endpoint& to) { return socket_.SendTo(bytes, to); }
  net::Endpoint local() const { return socket_.LocalEndpoint(); }
  net::UdpSocket& socket() { return socket_; }
  // Receives one datagram into `buffer`: its length, or -1 past the deadline.
  ssize_t Receive(uint8_t* buffer, size_t capacity, uint64_t deadline_ns);
  // Empties the socket of answers that came after their frame was given up.
  void Drain(uint8_t* buffer, size_t capacity);

 private:
  net::UdpSocket socket_;
};

}  // namespace animera::bench
