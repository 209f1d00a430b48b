// SPDX-License-Identifier: MIT
#include "python_peer.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

extern char** environ;

namespace animera::test {

PythonPeer::PythonPeer(const std::string& script, const std::vector<std::string>& args) {
  std::vector<std::string> words = {kSystemPython, "-u", script};
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& word : words) argv.push_back(word.data());
  argv.push_back(nullptr);
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    error_ = std::strerror(errno);
    return;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  const int rc = posix_spawn(&pid_, kSystemPython, &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (rc != 0) {
    pid_ = -1;
    ::close(fds[0]);
    error_ = std::strerror(rc);
    return;
  }
  out_ = fds[0];
}

PythonPeer::~PythonPeer() {
  if (out_ >= 0) ::close(out_);
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
}

std::optional<std::string> PythonPeer::ReadLine(Clock::time_point deadline) {
  for (;;) {
    if (const size_t end = pending_.find('\n'); end != std::string::npos) {
      std::string line = pending_.substr(0, end);
      pending_.erase(0, end + 1);
      return line;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    pollfd p{out_, POLLIN, 0};
    if (out_ < 0 || left <= 0 || ::poll(&p, 1, static_cast<int>(left)) <= 0) return std::nullopt;
    char chunk[4096];
    const ssize_t n = ::read(out_, chunk, sizeof chunk);
    if (n <= 0) {
      if (pending_.empty()) return std::nullopt;
      return std::exchange(pending_, {});
    }
    pending_.append(chunk, static_cast<size_t>(n));
  }
}

::testing::AssertionResult PythonPeerAvailable(const std::string& script) {
  if (::access(kSystemPython, X_OK) != 0) {
    return ::testing::AssertionFailure() << kSystemPython << " is missing: the cross-check needs Debian's python3 "
                                         << "and python3-liblo (apt install python3-liblo)";
  }
  if (::access(script.c_str(), R_OK) != 0) return ::testing::AssertionFailure() << script << " is missing";
  return ::testing::AssertionSuccess();
}

}  // namespace animera::test
