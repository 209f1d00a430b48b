// SPDX-License-Identifier: MIT
//
// A Python script as a child process, for the cross-checks against implementations we did not write
// (Debian's python3-liblo: tests/osc/liblo_peer.py, tests/vmc/liblo_marionette.py). Started with
// posix_spawn under the system Python (not whatever python3 is first on PATH), its stdout read line by
// line against a deadline, its stderr left on the test's. Killed and reaped when the object goes, so a
// stuck peer never outlives the test.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace animera::test {

// Debian's interpreter, where python3-liblo is installed.
inline constexpr const char* kSystemPython = "/usr/bin/python3";

class PythonPeer {
 public:
  using Clock = std::chrono::steady_clock;

  // Runs `kSystemPython -u script args...`; started() says whether it did.
  PythonPeer(const std::string& script, const std::vector<std::string>& args);
  ~PythonPeer();
  PythonPeer(const PythonPeer&) = delete;
  PythonPeer& operator=(const PythonPeer&) = delete;

  bool started() const { return out_ >= 0; }
  const std::string& error() const { return error_; }  // why it did not start

  // The next line without its '\n'; nullopt at the end of its output or at the deadline.
  std::optional<std::string> ReadLine(Clock::time_point deadline);

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  std::string pending_, error_;
};

// Fails (never skips) without the system Python or the script: CI installs python3-liblo, and a
// cross-check that silently does not run checks nothing.
::testing::AssertionResult PythonPeerAvailable(const std::string& script);

}  // namespace animera::test
