// SPDX-License-Identifier: MIT
#include "server_process.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <thread>

#include "net/udp_socket.h"

namespace animera::bench {
namespace {

uint64_t StatusField(pid_t pid, const std::string& field) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind(field, 0) == 0) return std::stoull(line.substr(field.size())) * 1024;
  }
  return 0;
}

}  // namespace

Result<ServerProcess> ServerProcess::Start(const std::vector<std::string>& extra) {
  // Two free ports: the kernel's choice for one, and the next one up.
  Result<net::UdpSocket> probe = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), {});
  if (!probe) return probe.error();
  const uint16_t port = probe->LocalEndpoint().port();
  probe->Close();
  ServerProcess p;
  p.ingress_ = net::Endpoint::LoopbackV4(port);
  p.subscribers_ = net::Endpoint::LoopbackV4(static_cast<uint16_t>(port + 1));
  std::vector<std::string> args = {"animera", "serve", "--ingress", p.ingress_.ToString(), "--subscribers",
                                   p.subscribers_.ToString(), "--quiet", "--no-display"};
  args.insert(args.end(), extra.begin(), extra.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  p.pid_ = fork();
  if (p.pid_ == 0) {
    execv("/proc/self/exe", argv.data());
    _exit(127);
  }
  if (p.pid_ < 0) return MakeError("cannot start a server process");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  return p;
}

Result<ServerProcess> ServerProcess::StartWithSettings(const std::string& settings) {
  const std::string path = "/tmp/animera-bench-" + std::to_string(getpid()) + ".conf";
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return MakeError("cannot write " + path);
  std::fputs(settings.c_str(), f);
  std::fclose(f);
  Result<ServerProcess> server = Start({"--config", path});  // read by the time Start returns
  std::remove(path.c_str());
  return server;
}

ServerProcess::ServerProcess(ServerProcess&& other) noexcept
    : pid_(std::exchange(other.pid_, -1)), ingress_(other.ingress_), subscribers_(other.subscribers_) {}

ServerProcess::~ServerProcess() {
  if (pid_ <= 0) return;
  kill(pid_, SIGTERM);
  int status = 0;
  waitpid(pid_, &status, 0);
}

uint64_t ServerProcess::PeakRss() const { return StatusField(pid_, "VmHWM:"); }
uint64_t ServerProcess::Rss() const { return StatusField(pid_, "VmRSS:"); }

}  // namespace animera::bench
