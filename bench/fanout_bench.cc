// SPDX-License-Identifier: MIT
#include "fanout_bench.h"

#include <dirent.h>
#include <poll.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <thread>

#include "server_process.h"
#include "client/sender.h"
#include "io/formats.h"
#include "net/udp_socket.h"

namespace animera::bench {
namespace {

using namespace std::chrono_literals;
constexpr size_t kUdpIpHeaders = 28;
const char* const kGroup = "239.255.80.1";

// Nanoseconds every thread of `pid` has run so far.
uint64_t CpuNs(pid_t pid) {
  const std::string tasks = "/proc/" + std::to_string(pid) + "/task";
  uint64_t total = 0;
  DIR* dir = opendir(tasks.c_str());
  if (dir == nullptr) return 0;
  while (const dirent* e = readdir(dir)) {
    if (e->d_name[0] == '.') continue;
    std::ifstream stat(tasks + "/" + e->d_name + "/schedstat");
    uint64_t ran = 0;
    if (stat >> ran) total += ran;
  }
  closedir(dir);
  return total;
}

// The receivers of one case and what each got: TargetFrames only (a group's descriptions are not frames).
struct Receivers {
  std::vector<net::UdpSocket> sockets;
  std::vector<uint64_t> frames, bytes;
  std::atomic<bool> stop{false};

  void Run() {
    std::vector<pollfd> fds;
    for (const net::UdpSocket& s : sockets) fds.push_back({s.fd(), POLLIN, 0});
    net::ReceiveBatch batch(32);
    while (!stop.load(std::memory_order_relaxed)) {
      if (::poll(fds.data(), fds.size(), 50) <= 0) continue;
      for (size_t i = 0; i < fds.size(); ++i) {
        if (fds[i].revents == 0) continue;
        for (int n; (n = sockets[i].Receive(batch)) > 0;) {
          for (const net::ReceivedDatagram& d : batch.datagrams()) {
            if (d.bytes.size() < 8 || std::string_view(reinterpret_cast<const char*>(d.bytes.data()) + 4, 4) != "AMTF") continue;
            ++frames[i];
            bytes[i] += d.bytes.size();
          }
        }
      }
    }
  }
};

Result<FanoutCase> RunCase(size_t count, bool multicast, const FanoutBenchOptions& options) {
  Receivers r;
  std::string settings;
  uint16_t group_port = 0;
  for (size_t i = 0; i < count; ++i) {
    const net::Endpoint at = multicast ? net::Endpoint::Parse(std::string(kGroup) + ":" + std::to_string(group_port)).value()
                                       : net::Endpoint::LoopbackV4(0);
    Result<net::UdpSocket> s = net::UdpSocket::Bind(at, {.receive_buffer_bytes = 4 << 20, .reuse_address = multicast});
    if (!s) return s.error();
    if (multicast) {
      if (Status joined = s->JoinGroup(at, "lo"); !joined) return joined.error();
      group_port = s->LocalEndpoint().port();
    } else {
      settings += "destination " + s->LocalEndpoint().ToString() + " stream fanout character humanik\n";
    }
    r.sockets.push_back(std::move(*s));
  }
  if (multicast) settings += "destination " + std::string(kGroup) + ":" + std::to_string(group_port) + " stream fanout character humanik interface lo\n";
  r.frames.assign(count, 0);
  r.bytes.assign(count, 0);
  Result<ServerProcess> server = ServerProcess::StartWithSettings(settings);
  if (!server) return server.error();
  Result<client::Sender> sender = client::Sender::Open(server->ingress(), "fanout");
  if (!sender) return sender.error();
  Result<CharacterFile> cmu = LoadCharacter("cmu", SkeletonOnly());
  if (!cmu) return cmu.error();
  if (Status s = sender->Announce(cmu->skeleton); !s) return s.error();
  std::this_thread::sleep_for(300ms);  // the retarget built
  std::thread receiving([&r] { r.Run(); });

  const std::vector<Quat> pose(cmu->skeleton.size(), kIdentityQuat);
  const auto period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / options.rate_hz));
  const size_t per_window = static_cast<size_t>(options.rate_hz);
  const size_t windows = std::max<size_t>(1, static_cast<size_t>(options.seconds));
  std::vector<double> cpu_per_frame;
  FanoutCase c{count, multicast};
  auto next = std::chrono::steady_clock::now();
  for (size_t w = 0; w < windows; ++w) {
    const uint64_t cpu_before = CpuNs(server->pid());
    for (size_t f = 0; f < per_window; ++f) {
      if (sender->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok()) ++c.frames_sent;
      next += period;
      std::this_thread::sleep_until(next);
    }
    cpu_per_frame.push_back(static_cast<double>(CpuNs(server->pid()) - cpu_before) / static_cast<double>(per_window));
  }
  std::this_thread::sleep_for(100ms);
  r.stop = true;
  receiving.join();
  std::sort(cpu_per_frame.begin(), cpu_per_frame.end());
  c.cpu_ns_per_frame = cpu_per_frame[cpu_per_frame.size() / 2];
  uint64_t fewest = r.frames[0], datagrams = 0, bytes = 0;
  for (size_t i = 0; i < count; ++i) {
    fewest = std::min(fewest, r.frames[i]);
    datagrams += r.frames[i];
    bytes += r.bytes[i] + kUdpIpHeaders * r.frames[i];
  }
  // A group's datagram is on the wire once however many receivers copy it.
  if (multicast) datagrams = r.frames[0], bytes = r.bytes[0] + kUdpIpHeaders * r.frames[0];
  const double sent = static_cast<double>(std::max<uint64_t>(1, c.frames_sent));
  c.datagrams_per_frame = static_cast<double>(datagrams) / sent;
  c.bytes_per_frame = static_cast<double>(bytes) / sent;
  c.worst_share = static_cast<double>(fewest) / sent;
  return c;
}

}  // namespace

Result<FanoutReport> RunFanoutBench(const FanoutBenchOptions& options) {
  FanoutReport report{options, {}};
  for (size_t n : options.receivers) {
    for (bool multicast : {false, true}) {
      Result<FanoutCase> c = RunCase(n, multicast, options);
      if (!c) return MakeError(std::string("fanout to ") + std::to_string(n) + (multicast ? " by multicast" : " by unicast") + ": " + c.message());
      report.cases.push_back(*c);
    }
  }
  return report;
}

std::string FormatFanoutReport(const FanoutReport& report) {
  char line[256];
  std::string out = "receivers  transport  server CPU/frame  datagrams/frame  bytes/frame  worst receiver\n";
  std::string json = "{\"bench\":\"fanout\",\"rate_hz\":" + std::to_string(report.options.rate_hz) + ",\"cases\":[";
  for (const FanoutCase& c : report.cases) {
    std::snprintf(line, sizeof line, "%9zu  %-9s  %13.1f us  %15.2f  %11.0f  %13.1f %%\n", c.receivers, c.multicast ? "multicast" : "unicast",
                  c.cpu_ns_per_frame / 1e3, c.datagrams_per_frame, c.bytes_per_frame, 100 * c.worst_share);
    out += line;
    std::snprintf(line, sizeof line,
                  "%s{\"receivers\":%zu,\"multicast\":%s,\"frames\":%llu,\"cpu_us_per_frame\":%.2f,\"datagrams_per_frame\":%.3f,"
                  "\"bytes_per_frame\":%.1f,\"worst_share\":%.4f}",
                  &c == &report.cases.front() ? "" : ",", c.receivers, c.multicast ? "true" : "false",
                  static_cast<unsigned long long>(c.frames_sent), c.cpu_ns_per_frame / 1e3, c.datagrams_per_frame, c.bytes_per_frame,
                  c.worst_share);
    json += line;
  }
  return out + json + "]}\n";
}

}  // namespace animera::bench
