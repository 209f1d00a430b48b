// SPDX-License-Identifier: MIT
//
// Loopback fixtures for the tests that run the real thing over UDP: a server in a thread, and a bare
// socket that collects whatever is sent to it.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "net/udp_socket.h"
#include "server/server.h"

namespace animera::test {

// A server on 127.0.0.1 (ephemeral ports unless other addresses are given), running in a thread for the fixture's lifetime.
// Stats are reported every 50 ms so tests see them soon.
class RunningServer {
 public:
  explicit RunningServer(server::ServerConfig config = server::DefaultServerConfig(),
                         std::vector<std::string> ingress = {"127.0.0.1:0"},
                         std::vector<std::string> subscribers = {"127.0.0.1:0"});
  ~RunningServer();
  // The bound addresses, in the order given.
  net::Endpoint ingress(size_t i = 0) const { return server_->Bound("ingress").at(i); }
  net::Endpoint subscribers(size_t i = 0) const { return server_->Bound("subscribers").at(i); }
  server::Server& get() { return *server_; }
  // Waits until the server counts at least `n` subscriptions (pending ones too), as its stats say
  // every 50 ms; false after `timeout`. A test's source starts after this rather than after a sleep.
  bool WaitForSubscribers(uint32_t n, std::chrono::milliseconds timeout = std::chrono::milliseconds(5000));

 private:
  std::unique_ptr<server::Server> server_;
  std::thread thread_;
};

struct CollectedDatagram {
  std::vector<uint8_t> bytes;
  uint64_t receive_ns;
};

// Collects every datagram sent to its port, with receive times, on its own thread.
class DatagramCollector {
 public:
  DatagramCollector();
  ~DatagramCollector();
  net::Endpoint endpoint() const { return socket_.LocalEndpoint(); }
  // Waits until `n` datagrams have arrived (or the timeout), then returns all so far.
  std::vector<CollectedDatagram> Wait(size_t n, std::chrono::milliseconds timeout = std::chrono::milliseconds(3000));

 private:
  void Run();

  net::UdpSocket socket_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<CollectedDatagram> received_;
};

}  // namespace animera::test
