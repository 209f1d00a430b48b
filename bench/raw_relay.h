// SPDX-License-Identifier: MIT
//
// The physical floor the server is measured against: a UDP relay on loopback that does no work at all.
// Each datagram it receives is answered with a datagram of `reply_bytes` to each of `fan_out`
// destinations (the sender, when none are given), so it moves exactly the bytes the server moves.
//
// Modes, one per server mode:
//   kBlocking   recvfrom + sendto on a blocking socket: 2 system calls per hop, the minimum;
//   kBusyPoll   the same on a non-blocking socket, spinning instead of sleeping;
//   kBatched    recvmmsg + sendmmsg in batches, for throughput.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "base/result.h"
#include "net/endpoint.h"
#include "net/udp_socket.h"

namespace animera::bench {

enum class RelayMode { kBlocking, kBusyPoll, kBatched };

class RawRelay {
 public:
  // Binds 127.0.0.1:0 and starts the relay thread. `destinations` empty: reply to each sender.
  // `cpu` >= 0 pins the relay thread to that CPU.
  static Result<std::unique_ptr<RawRelay>> Start(RelayMode mode, size_t reply_bytes,
                                                 std::vector<net::Endpoint> destinations = {}, int cpu = -1);
  ~RawRelay();

  const net::Endpoint& endpoint() const { return endpoint_; }
  uint64_t received() const { return received_.load(std::memory_order_relaxed); }
  uint64_t sent() const { return sent_.load(std::memory_order_relaxed); }

 private:
  RawRelay() = default;
  void Run();

  RelayMode mode_ = RelayMode::kBlocking;
  size_t reply_bytes_ = 0;
  std::vector<net::Endpoint> destinations_;
  net::UdpSocket socket_;
  net::Endpoint endpoint_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> received_{0}, sent_{0};
  std::thread thread_;
};

}  // namespace animera::bench
