// SPDX-License-Identifier: MIT
//
// `animera serve`: the engine (engine/engine.h) on a libuv event loop, the shell around it. Each
// listening socket (server/sockets.h: one per configured listener, its decoder from the listener
// registry) is a uv_poll_t driving our own batched system calls (recvmmsg until the socket is drained);
// what the engine sends leaves through the send path (server/send_path.h); retarget builds and reloads
// go to the server's worker threads (server/background.h, server/worker_pool.h); clock deliveries
// wake on a timer of their own (server/delivery_clock.h); SIGINT/SIGTERM stop the loop, SIGHUP reloads
// the configuration (a bad one keeps the old and says why), and a timer drives expiry and the stats
// (server/stats_report.h). How the loop waits is server/run_modes.h. The shell knows no protocol: only
// the registries' rows.
#pragma once

#include <atomic>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "base/result.h"
#include "engine/pose_board.h"
#include "net/endpoint.h"
#include "protocols/control.h"
#include "server/config.h"
#include "server/stats_report.h"

namespace animera::server {

struct ServeOptions {
  std::string config_path;           // for SIGHUP reloads; empty: the embedded defaults
  bool display = false;              // the live one-line stats display (on stderr)
  bool summary = true;               // the summary at exit (on stdout)
  double duration_seconds = 0;       // stop after this long; 0: until a signal or Stop()
  // SIGINT/SIGTERM stop the server, SIGHUP reloads (off for servers embedded in tests). Once the server
  // is destroyed SIGINT and SIGTERM are ignored: the process is ending and its summary is written.
  bool handle_signals = true;
  bool busy_poll = false;            // spin on the sockets instead of sleeping: a core for microseconds
  // 1-99: Run raises its thread to SCHED_FIFO at this priority for the loop (and restores it after), so
  // a wake-up preempts ordinary threads at once instead of after the scheduler's granularity
  // (milliseconds on a busy machine). Retarget builds and the other threads keep the ordinary policy.
  // Not with busy_poll (a real-time thread that never sleeps is throttled by the kernel). Not allowed
  // (no CAP_SYS_NICE, RLIMIT_RTPRIO too low): a lower nice value where allowed, and one line on the log
  // (server/realtime.h). 0: the thread keeps its priority (the default here; `serve` asks for
  // kDefaultRealtimePriority unless told not to).
  int realtime_priority = 0;
  bool realtime_by_default = false;  // the operator did not ask: where not allowed, a note, not a warning
  // Publish poses to a pose board (engine/pose_board.h) for observers on other threads (the viewer): at
  // most one per stream every pose_board_interval_ns (120 Hz, twice the viewer's rate, by default).
  bool pose_board = false;
  uint64_t pose_board_interval_ns = 1'000'000'000 / 120;
  FILE* log = stderr;                // messages (reloads, bind warnings)
  // Applied to every configuration SIGHUP reloads, so what the command line added (`--vmc-out`, ...)
  // outlives a reload. Runs on a worker thread; a failure keeps the running configuration.
  std::function<Status(ServerConfig&)> adjust;
};

class Server {
 public:
  // Binds every configured address (an address that cannot be bound is an error, except that IPv6
  // loopback is skipped with a warning on machines without IPv6).
  static Result<std::unique_ptr<Server>> Start(ServerConfig config, ServeOptions options);
  ~Server();

  // Runs the loop until Stop, a signal or the duration; returns the process exit code.
  int Run();
  // Thread-safe.
  void Stop();

  // The addresses bound for the listeners of `kind` (a registry row's name), in the configuration's
  // order, with the real ports (useful when the configuration asked for port 0).
  std::vector<net::Endpoint> Bound(std::string_view kind) const;
  // Every bound listener: its kind's name and address, in the configuration's order.
  std::vector<std::pair<std::string, net::Endpoint>> Listening() const;
  // Thread-safe: how often the loop took its fast path (waiting in one ingress socket's receive call
  // instead of epoll while all frames arrived there).
  uint64_t fast_path_entries() const;
  // Thread-safe: how often control traffic ended a fast-path wait early (server/fast_path_waker.h).
  uint64_t fast_path_wakes() const;
  // Thread-safe: the latest stats, refreshed by the loop at each stats interval.
  StatsInfo LatestStats() const;
  // With ServeOptions::pose_board, the board the engine publishes to (thread-safe; lives as long as the
  // server); else null.
  const engine::PoseBoard* poses() const;

  struct Loop;  // the loop's state, in server.cc

 private:
  explicit Server(std::unique_ptr<Loop> loop);
  std::unique_ptr<Loop> loop_;
};

}  // namespace animera::server
