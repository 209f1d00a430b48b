// SPDX-License-Identifier: MIT
#include "latency_bench.h"

#include <time.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>

#include "base/text_reader.h"
#include "io/formats.h"
#include "net/udp_socket.h"
#include "relay_path.h"
#include "server_path.h"
#include "svg_plot.h"
#include "synthetic_rig.h"

namespace animera::bench {

using net::MonotonicNowNs;

Result<LatencyReport> RunLatencyBench(const LatencyBenchOptions& options) {
  LatencyReport report;
  report.options = options;
  const SyntheticPair pair = MakeSyntheticPair(options.joints, 150, /*source_axes=*/false);
  const Skeleton cmu = options.vmc ? LoadCharacter("cmu", SkeletonOnly()).value().skeleton : Skeleton();
  const Skeleton& source = options.vmc ? cmu : pair.source;
  const size_t joints = source.size();
  std::vector<Quat> pose(joints, kIdentityQuat);
  const uint64_t period = static_cast<uint64_t>(1e9 / options.rate_hz);
  const uint64_t frames = static_cast<uint64_t>(options.seconds * options.rate_hz);
  const uint64_t warmup = static_cast<uint64_t>(options.warmup_seconds * options.rate_hz);
  const RelayMode relay_mode = options.busy_poll ? RelayMode::kBusyPoll : RelayMode::kBlocking;
  auto wait = [&](uint64_t i, uint64_t start) {
    const uint64_t deadline = start + i * period;
    const timespec t{static_cast<time_t>(deadline / 1'000'000'000), static_cast<long>(deadline % 1'000'000'000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr) != 0) {
    }
  };
  auto move = [&](uint64_t i) { pose[i % joints] = FromGlm(glm::angleAxis(0.001 * static_cast<double>(i), glm::dvec3(0, 1, 0))); };

  ServerPath server_path;
  if (Status s = server_path.Start(options, source, pair.target); !s) return s.error();
  server_path.RoundTrip(pose, nullptr);  // learn the answer's size for the relay
  report.request_bytes = server_path.frame().size();
  report.reply_bytes = server_path.reply_bytes();
  const std::vector<uint8_t> request(server_path.frame().begin(), server_path.frame().end());
  RelayPath relay_path;

  if (options.viewer && (options.busy_poll || options.to || options.vmc)) {
    return MakeError("--viewer compares two servers of our own in blocking mode with native output");
  }
  ServerPath viewer_path;
  if (options.viewer) {
    if (Status s = viewer_path.Start(options, source, pair.target, /*with_viewer=*/true); !s) return s.error();
  }

  if (!options.busy_poll) {
    // Blocking: every path up at once, frames taking turns between them.
    if (Status s = relay_path.Start(relay_mode, report.reply_bytes); !s) return s.error();
    const uint64_t start = MonotonicNowNs() + 10'000'000;
    const uint64_t paths = options.viewer ? 3 : 2;
    for (uint64_t i = 0; i < warmup + frames; ++i) {
      wait(i, start);
      move(i);
      LatencyReport* counted = i >= warmup ? &report : nullptr;
      // With three paths the order turns each round, so no path always follows the same one.
      const uint64_t turn = options.viewer ? (i + i / paths) % paths : i % paths;
      if (turn == 0) {
        server_path.RoundTrip(pose, counted);
      } else if (turn == 1 && options.viewer) {
        viewer_path.RoundTrip(pose, counted);
      } else {
        relay_path.RoundTrip(request, counted);
      }
    }
    viewer_path.ReportViewer(report);
    return report;
  }

  // Busy-poll: a spinning server and a spinning relay would need more cores than a small machine has
  // next to the client, so they take turns in short phases of the same run, each spinning alone.
  constexpr int kPhases = 40;  // short phases, so a disturbance falls on both paths alike
  const uint64_t per_phase = std::max<uint64_t>(1, frames / kPhases), warm_per_phase = std::max<uint64_t>(10, warmup / kPhases);
  server_path.Stop();
  for (int phase = 0; phase < 2 * kPhases; ++phase) {
    const bool on_server = phase % 2 == 0;
    if (on_server) {
      if (Status s = server_path.Start(options, source, pair.target); !s) return s.error();
      server_path.BreakJitterSeries();
    } else {
      if (Status s = relay_path.Start(relay_mode, report.reply_bytes); !s) return s.error();
    }
    const uint64_t start = MonotonicNowNs() + 5'000'000;
    for (uint64_t i = 0; i < warm_per_phase + per_phase; ++i) {
      wait(i, start);
      move(i);
      LatencyReport* counted = i >= warm_per_phase ? &report : nullptr;
      if (on_server) {
        server_path.RoundTrip(pose, counted);
      } else {
        relay_path.RoundTrip(request, counted);
      }
    }
    on_server ? server_path.Stop() : relay_path.Stop();
  }
  return report;
}

namespace {

struct Quantiles {
  uint64_t p50, p90, p99, p999, max;
};
Quantiles Of(const LatencyHistogram& h) {
  return {h.Percentile(0.5), h.Percentile(0.9), h.Percentile(0.99), h.Percentile(0.999), h.max()};
}
double Us(uint64_t ns) { return static_cast<double>(ns) / 1e3; }
double Ratio(uint64_t a, uint64_t b) { return b ? static_cast<double>(a) / static_cast<double>(b) : 0.0; }

std::string QuantilesJson(const Quantiles& q) {
  char s[256];
  std::snprintf(s, sizeof s, "{\"p50\":%.2f,\"p90\":%.2f,\"p99\":%.2f,\"p99_9\":%.2f,\"max\":%.2f}", Us(q.p50), Us(q.p90),
                Us(q.p99), Us(q.p999), Us(q.max));
  return s;
}

}  // namespace

std::string FormatLatencyReport(const LatencyReport& r) {
  std::string out;
  char line[512];
  const Quantiles s = Of(r.server.round_trip), w = Of(r.raw.round_trip);
  std::snprintf(line, sizeof line,
                "latency benchmark: %s, %.0f Hz (%s), %.1f s, %s mode\n"
                "  datagrams: %zu bytes in, %zu bytes out%s\n",
                r.options.vmc ? "VMC out (cmu to the unity character, 55 bones)" : (std::to_string(r.options.joints) + " joints").c_str(),
                r.options.rate_hz, r.options.viewer ? "server, server with a viewer and raw relay in turn" : "alternating server and raw relay",
                r.options.seconds, r.options.busy_poll ? "busy-poll" : "blocking", r.request_bytes, r.reply_bytes,
                r.options.vmc ? " (the last of the frame's bundles; the round trip ends when it arrives)" : "");
  out += line;
  out += "  round trip (us)        p50      p90      p99    p99.9      max   frames  lost\n";
  std::snprintf(line, sizeof line, "  server           %8.2f %8.2f %8.2f %8.2f %8.2f %8" PRIu64 " %5" PRIu64 "\n", Us(s.p50), Us(s.p90),
                Us(s.p99), Us(s.p999), Us(s.max), r.server.sent, r.server.lost);
  out += line;
  std::snprintf(line, sizeof line, "  raw relay        %8.2f %8.2f %8.2f %8.2f %8.2f %8" PRIu64 " %5" PRIu64 "\n", Us(w.p50), Us(w.p90),
                Us(w.p99), Us(w.p999), Us(w.max), r.raw.sent, r.raw.lost);
  out += line;
  std::snprintf(line, sizeof line, "  server / raw     %8.3f %8.3f %8.3f %8.3f %8.3f\n", Ratio(s.p50, w.p50), Ratio(s.p90, w.p90),
                Ratio(s.p99, w.p99), Ratio(s.p999, w.p999), Ratio(s.max, w.max));
  out += line;
  const Quantiles v = Of(r.with_viewer.round_trip), vs = Of(r.with_viewer_stage), ss = Of(r.server_stage);
  if (r.options.viewer) {
    std::snprintf(line, sizeof line, "  server + viewer  %8.2f %8.2f %8.2f %8.2f %8.2f %8" PRIu64 " %5" PRIu64 "\n", Us(v.p50), Us(v.p90),
                  Us(v.p99), Us(v.p999), Us(v.max), r.with_viewer.sent, r.with_viewer.lost);
    out += line;
    std::snprintf(line, sizeof line, "  viewer / none    %8.3f %8.3f %8.3f %8.3f %8.3f   (round trip)\n", Ratio(v.p50, s.p50),
                  Ratio(v.p90, s.p90), Ratio(v.p99, s.p99), Ratio(v.p999, s.p999), Ratio(v.max, s.max));
    out += line;
    std::snprintf(line, sizeof line, "  viewer / none    %8.3f %8.3f %8.3f %8.3f %8.3f   (server stage: %.2f us p50 with, %.2f us without)\n",
                  Ratio(vs.p50, ss.p50), Ratio(vs.p90, ss.p90), Ratio(vs.p99, ss.p99), Ratio(vs.p999, ss.p999), Ratio(vs.max, ss.max),
                  Us(vs.p50), Us(ss.p50));
    out += line;
    std::snprintf(line, sizeof line, "  viewer: %" PRIu64 " frame messages composed, %" PRIu64 " sent to its page (%" PRIu64
                  " skipped), %" PRIu64 " bytes read by the page\n",
                  r.viewer_ticks, r.viewer_frames_sent, r.viewer_frames_skipped, r.page_bytes);
    out += line;
  }
  if (r.options.vmc) out += "  server stages: VMC carries no timestamps, so only round trips are timed\n";
  if (!r.options.vmc) out += "  server stages (us)     p50      p90      p99    p99.9      max\n";
  for (const auto& [name, h] : {std::pair{"network in", &r.network_in}, std::pair{"server", &r.server_stage},
                                std::pair{"network out", &r.network_out}, std::pair{"jitter", &r.jitter}}) {
    if (r.options.vmc) break;
    const Quantiles q = Of(*h);
    std::snprintf(line, sizeof line, "  %-15s %8.2f %8.2f %8.2f %8.2f %8.2f\n", name, Us(q.p50), Us(q.p90), Us(q.p99), Us(q.p999),
                  Us(q.max));
    out += line;
  }
  std::snprintf(line, sizeof line,
                "{\"benchmark\":\"latency\",\"mode\":\"%s\",\"output\":\"%s\",\"joints\":%zu,\"rate_hz\":%.0f,\"seconds\":%.2f,"
                "\"request_bytes\":%zu,\"reply_bytes\":%zu,\"unit\":\"us\",",
                r.options.busy_poll ? "busy-poll" : "blocking", r.options.vmc ? "vmc" : "native", r.options.joints, r.options.rate_hz,
                r.options.seconds, r.request_bytes, r.reply_bytes);
  out += line;
  out += "\"server\":" + QuantilesJson(s) + ",\"raw\":" + QuantilesJson(w) + ",";
  std::snprintf(line, sizeof line,
                "\"ratio\":{\"p50\":%.3f,\"p90\":%.3f,\"p99\":%.3f,\"p99_9\":%.3f,\"max\":%.3f},", Ratio(s.p50, w.p50),
                Ratio(s.p90, w.p90), Ratio(s.p99, w.p99), Ratio(s.p999, w.p999), Ratio(s.max, w.max));
  out += line;
  out += "\"stages\":{\"network_in\":" + QuantilesJson(Of(r.network_in)) + ",\"server\":" + QuantilesJson(Of(r.server_stage)) +
         ",\"network_out\":" + QuantilesJson(Of(r.network_out)) + "},\"jitter\":" + QuantilesJson(Of(r.jitter)) + ",";
  if (r.options.viewer) {
    out += "\"with_viewer\":" + QuantilesJson(v) + ",\"with_viewer_stage\":" + QuantilesJson(vs) + ",";
    std::snprintf(line, sizeof line,
                  "\"viewer_ratio\":{\"p50\":%.3f,\"p99\":%.3f,\"stage_p50\":%.3f,\"stage_p99\":%.3f},\"viewer\":{\"ticks\":%" PRIu64
                  ",\"frames_sent\":%" PRIu64 ",\"frames_skipped\":%" PRIu64 ",\"page_bytes\":%" PRIu64 ",\"frames\":%" PRIu64
                  ",\"lost\":%" PRIu64 "},",
                  Ratio(v.p50, s.p50), Ratio(v.p99, s.p99), Ratio(vs.p50, ss.p50), Ratio(vs.p99, ss.p99), r.viewer_ticks,
                  r.viewer_frames_sent, r.viewer_frames_skipped, r.page_bytes, r.with_viewer.sent, r.with_viewer.lost);
    out += line;
  }
  std::snprintf(line, sizeof line, "\"frames\":{\"server\":%" PRIu64 ",\"raw\":%" PRIu64 "},\"lost\":{\"server\":%" PRIu64
                ",\"raw\":%" PRIu64 "}}\n",
                r.server.sent, r.raw.sent, r.server.lost, r.raw.lost);
  out += line;
  return out;
}

}  // namespace animera::bench

namespace animera::bench {

Status WriteLatencySvg(const std::string& path, const LatencyReport& r) {
  // x: -log10(1 - p), so p50, p90, p99, p99.9 are evenly spaced; y: microseconds.
  auto curve = [](const LatencyHistogram& h) {
    std::vector<std::pair<double, double>> points;
    for (double x = 0.0; x <= 3.0001; x += 0.05) {
      const double p = 1.0 - std::pow(10.0, -x);
      points.emplace_back(x, static_cast<double>(h.Percentile(p)) / 1e3);
    }
    return points;
  };
  Chart chart;
  chart.title = "round trip, " + std::to_string(r.options.joints) + " joints at " + std::to_string(static_cast<int>(r.options.rate_hz)) +
                " Hz (" + (r.options.busy_poll ? "busy-poll" : "blocking") + ")";
  chart.x_label = "percentile";
  chart.y_label = "microseconds";
  chart.x_ticks = {{0.0, "p0"}, {0.30103, "p50"}, {1.0, "p90"}, {2.0, "p99"}, {3.0, "p99.9"}};
  chart.series.push_back({"server", "#d62728", curve(r.server.round_trip)});
  chart.series.push_back({"raw relay", "#1f77b4", curve(r.raw.round_trip)});
  return WriteFile(path, RenderSvg(chart));
}

}  // namespace animera::bench
