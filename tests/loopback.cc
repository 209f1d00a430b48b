// SPDX-License-Identifier: MIT
#include "loopback.h"

#include <poll.h>

#include <thread>
#include <utility>

#include <gtest/gtest.h>

namespace animera::test {

RunningServer::RunningServer(server::ServerConfig config, std::vector<std::string> ingress,
                             std::vector<std::string> subscribers) {
  EXPECT_TRUE(config.Listen("ingress", ingress).ok());
  EXPECT_TRUE(config.Listen("subscribers", subscribers).ok());
  config.stats_interval_ms = 50;
  server::ServeOptions options;
  options.handle_signals = false;
  options.summary = false;
  Result<std::unique_ptr<server::Server>> s = server::Server::Start(std::move(config), options);
  EXPECT_TRUE(s.ok()) << s.message();
  server_ = std::move(*s);
  thread_ = std::thread([this] { server_->Run(); });
}

RunningServer::~RunningServer() {
  server_->Stop();
  thread_.join();
}

bool RunningServer::WaitForSubscribers(uint32_t n, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (server_->LatestStats().subscribers < n) {
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

DatagramCollector::DatagramCollector() {
  Result<net::UdpSocket> s = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), {.receive_buffer_bytes = 4 << 20});
  EXPECT_TRUE(s.ok()) << s.message();
  socket_ = std::move(*s);
  thread_ = std::thread([this] { Run(); });
}

DatagramCollector::~DatagramCollector() {
  stop_ = true;
  thread_.join();
}

std::vector<CollectedDatagram> DatagramCollector::Wait(size_t n, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (received_.size() >= n || std::chrono::steady_clock::now() >= until) return received_;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void DatagramCollector::Run() {
  net::ReceiveBatch batch(16);
  while (!stop_) {
    pollfd fd{socket_.fd(), POLLIN, 0};
    if (::poll(&fd, 1, 5) <= 0) continue;
    const int n = socket_.Receive(batch);
    std::lock_guard lock(mutex_);
    for (int i = 0; i < n; ++i) {
      const net::ReceivedDatagram& d = batch[static_cast<size_t>(i)];
      received_.push_back({{d.bytes.begin(), d.bytes.end()}, d.receive_time_ns});
    }
  }
}

}  // namespace animera::test
