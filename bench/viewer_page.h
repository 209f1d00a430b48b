// SPDX-License-Identifier: MIT
//
// A page of the web viewer for `animera bench latency --viewer`: a WebSocket connection on its own
// thread that takes every byte the viewer sends, as a browser tab showing the figures would.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>

#include "base/result.h"
#include "net/endpoint.h"

namespace animera::bench {

class ViewerPage {
 public:
  ViewerPage() = default;
  ViewerPage(const ViewerPage&) = delete;
  ViewerPage& operator=(const ViewerPage&) = delete;
  ~ViewerPage();

  // Connects to the viewer at `viewer`, upgrades to its WebSocket protocol and starts reading.
  Status Open(const net::Endpoint& viewer);
  // Bytes read so far (thread-safe).
  uint64_t bytes() const { return bytes_.load(std::memory_order_relaxed); }

 private:
  int fd_ = -1;
  std::thread reader_;
  std::atomic<uint64_t> bytes_{0};
};

}  // namespace animera::bench
