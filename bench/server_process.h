// SPDX-License-Identifier: MIT
//
// `animera serve` as a process of its own (this binary, re-executed), on two free loopback ports, so a
// benchmark can read the server's own resident memory. Stopped with SIGTERM when destroyed.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "base/result.h"
#include "net/endpoint.h"

namespace animera::bench {

class ServerProcess {
 public:
  // `extra`: more `animera serve` arguments (e.g. --config FILE).
  static Result<ServerProcess> Start(const std::vector<std::string>& extra = {});
  // With `settings` (lines of a configuration file, docs/server.md) as its --config.
  static Result<ServerProcess> StartWithSettings(const std::string& settings);
  ServerProcess(ServerProcess&& other) noexcept;
  ServerProcess& operator=(ServerProcess&&) = delete;
  ~ServerProcess();

  const net::Endpoint& ingress() const { return ingress_; }
  const net::Endpoint& subscribers() const { return subscribers_; }
  pid_t pid() const { return pid_; }
  // From /proc/PID/status: the peak (VmHWM) and the current (VmRSS) resident set, in bytes.
  uint64_t PeakRss() const;
  uint64_t Rss() const;

 private:
  ServerProcess() = default;
  pid_t pid_ = -1;
  net::Endpoint ingress_, subscribers_;
};

}  // namespace animera::bench
