// SPDX-License-Identifier: MIT
//
// What the server reports about itself: the live one-line stats display (rewritten in place on a
// terminal, a line per interval anywhere else), the latest snapshot for other threads, messages on the
// log that do not garble the display, and the summary at exit.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <mutex>
#include <string>

#include "protocols/control.h"

namespace animera::server {

// The summary printed at exit, and the body of the live line, from a stats snapshot.
std::string FormatSummary(const StatsInfo& stats);
std::string FormatStatsLine(const StatsInfo& now, const StatsInfo& before, double seconds);

class StatsReport {
 public:
  // `display`: the live line on `log`; `interval_ms`: how often it and the latest snapshot are renewed.
  StatsReport(FILE* log, bool display, uint32_t interval_ms, uint64_t now_ns);

  void set_interval(uint32_t interval_ms) { interval_ms_ = interval_ms; }
  // The loop's tick: once an interval has passed, a snapshot from `take` is displayed and kept.
  void Tick(uint64_t now_ns, const std::function<StatsInfo()>& take);
  // The snapshot to keep now (the final one).
  void Keep(StatsInfo stats);
  // Thread-safe: the latest snapshot kept.
  StatsInfo Latest() const;
  // A message on the log, on a line of its own.
  void Log(const std::string& message);
  // Ends the live line, if one is showing.
  void EndDisplay();

 private:
  FILE* log_;
  bool display_;
  bool in_place_;  // on a terminal the line is rewritten in place
  bool dirty_ = false;
  uint32_t interval_ms_;
  uint64_t last_ns_;
  StatsInfo previous_;
  mutable std::mutex latest_mutex_;  // guards latest_ only; the frame path never takes it
  StatsInfo latest_;
};

}  // namespace animera::server
