// SPDX-License-Identifier: MIT
#include "server/stats_report.h"

#include <unistd.h>

#include <cinttypes>

#include "protocols/drop_reason.h"

namespace animera::server {
namespace {

std::string Micros(uint64_t ns) {
  char s[32];
  if (ns < 10'000) std::snprintf(s, sizeof s, "%.1fus", static_cast<double>(ns) / 1e3);
  else if (ns < 10'000'000) std::snprintf(s, sizeof s, "%.0fus", static_cast<double>(ns) / 1e3);
  else std::snprintf(s, sizeof s, "%.0fms", static_cast<double>(ns) / 1e6);
  return s;
}

const StageLatencyInfo* Stage(const StatsInfo& s, std::string_view name) {
  for (const auto& l : s.latency) {
    if (l.stage == name) return &l;
  }
  return nullptr;
}

}  // namespace

std::string FormatStatsLine(const StatsInfo& now, const StatsInfo& before, double seconds) {
  char line[512];
  const double in = static_cast<double>(now.frames_in - before.frames_in) / seconds;
  const double out = static_cast<double>(now.frames_out - before.frames_out) / seconds;
  std::string latency;
  for (const char* name : {"server", "network_in"}) {
    if (const auto* l = Stage(now, name); l && l->count) latency += std::string(" | ") + name + " p50 " + Micros(l->p50_ns) + " p99 " + Micros(l->p99_ns);
  }
  std::string drops;
  for (const auto& [reason, count] : now.drops) drops += " " + reason + ":" + std::to_string(count);
  size_t stale = 0;
  for (const auto& s : now.streams) stale += s.stale;
  std::snprintf(line, sizeof line, "in %.0f/s out %.0f/s | streams %zu (%zu stale) subs %u%s | drops%s", in, out,
                now.streams.size(), stale, now.subscribers, latency.c_str(), drops.empty() ? " 0" : drops.c_str());
  return line;
}

std::string FormatSummary(const StatsInfo& s) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "summary: %.1f s, %" PRIu64 " datagrams in, %" PRIu64 " frames in, %" PRIu64
                " frames out, %u subscribers at exit\n",
                static_cast<double>(s.uptime_ns) * 1e-9, s.datagrams_in, s.frames_in, s.frames_out, s.subscribers);
  out += line;
  out += "latency (ns)        count       p50       p90       p99       max\n";
  for (const auto& l : s.latency) {
    std::snprintf(line, sizeof line, "  %-14s %8" PRIu64 " %9" PRIu64 " %9" PRIu64 " %9" PRIu64 " %9" PRIu64 "\n", l.stage.c_str(),
                  l.count, l.p50_ns, l.p90_ns, l.p99_ns, l.max_ns);
    out += line;
  }
  if (s.drops.empty()) {
    out += "drops: none\n";
  } else {
    out += "drops:\n";
    for (const auto& [reason, count] : s.drops) {
      std::string description(DropReasonDescription(std::string_view(reason)));
      if (description.empty()) description = reason;
      std::snprintf(line, sizeof line, "  %-15s %10" PRIu64 "  %s\n", reason.c_str(), count, description.c_str());
      out += line;
    }
  }
  for (const auto& st : s.streams) {
    std::snprintf(line, sizeof line, "stream %s: %" PRIu64 " frames, %" PRIu64 " missing, %" PRIu64 " restarts, %u subscribers%s\n",
                  st.name.c_str(), st.frames, st.gaps, st.restarts, st.subscribers, st.stale ? ", stale" : "");
    out += line;
  }
  return out;
}

StatsReport::StatsReport(FILE* log, bool display, uint32_t interval_ms, uint64_t now_ns)
    : log_(log), display_(display), in_place_(log != nullptr && isatty(fileno(log))), interval_ms_(interval_ms), last_ns_(now_ns) {}

void StatsReport::Tick(uint64_t now_ns, const std::function<StatsInfo()>& take) {
  if (now_ns - last_ns_ < uint64_t{interval_ms_} * 1'000'000) return;
  StatsInfo snapshot = take();
  if (display_) {
    const double seconds = static_cast<double>(now_ns - last_ns_) * 1e-9;
    const std::string line = FormatStatsLine(snapshot, previous_, seconds);
    if (in_place_) {
      std::fprintf(log_, "\r%s\033[K", line.c_str());
      dirty_ = true;
    } else {
      std::fprintf(log_, "%s\n", line.c_str());  // a log file or a pipe: one line per interval
    }
    std::fflush(log_);
  }
  last_ns_ = now_ns;
  previous_ = snapshot;
  Keep(std::move(snapshot));
}

void StatsReport::Keep(StatsInfo stats) {
  std::lock_guard lock(latest_mutex_);
  latest_ = std::move(stats);
}

StatsInfo StatsReport::Latest() const {
  std::lock_guard lock(latest_mutex_);
  return latest_;
}

void StatsReport::Log(const std::string& message) {
  EndDisplay();
  std::fprintf(log_, "animera serve: %s\n", message.c_str());
  std::fflush(log_);
}

void StatsReport::EndDisplay() {
  if (dirty_) std::fputc('\n', log_), dirty_ = false;
}

}  // namespace animera::server
