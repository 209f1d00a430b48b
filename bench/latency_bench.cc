// SPDX-License-Identifier: MIT
#include "latency_bench.h"

#include <poll.h>
#include <time.h>
#include <unistd.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>

#include "base/text_reader.h"
#include "dds_path.h"
#include "io/formats.h"
#include "net/udp_socket.h"
#include "relay_path.h"
#include "server_path.h"
#include "source_path.h"
#include "svg_plot.h"
#include "synthetic_rig.h"

namespace animera::bench {

using net::MonotonicNowNs;

// --viewer-hold: the viewer's URL on stderr, then, until a line arrives on stdin, a frame to each server
// every 10 ms, uncounted, so their subscriptions stay alive and a page loading meanwhile shows poses.
Status HoldUntilALine(const std::string& url, ServerPath& plain, ServerPath& viewed, std::vector<Quat>& pose) {
  std::fprintf(stderr, "bench latency: viewer %s (measuring after a line on stdin)\n", url.c_str());
  std::fflush(stderr);
  for (uint64_t i = 0;; ++i) {
    pollfd in{STDIN_FILENO, POLLIN, 0};
    if (poll(&in, 1, 10) > 0) {
      char line[256];
      if (std::fgets(line, sizeof line, stdin) == nullptr) return MakeError("--viewer-hold: stdin ended before a line");
      return Ok{};
    }
    pose[i % pose.size()] = FromGlm(glm::angleAxis(0.01 * static_cast<double>(i), glm::dvec3(0, 1, 0)));
    plain.RoundTrip(pose, nullptr);
    viewed.RoundTrip(pose, nullptr);
    plain.KeepAlive(MonotonicNowNs());
    viewed.KeepAlive(MonotonicNowNs());
  }
}

// What every source's frames are retargeted onto: a full humanoid that each system's skeleton maps to
// by its joints' names, as tests/systems_test.cc retargets them.
constexpr std::string_view kSourceTarget = "humanik";

Result<LatencyReport> RunLatencyBench(const LatencyBenchOptions& options) {
  LatencyReport report;
  report.options = options;
  const SyntheticPair pair = MakeSyntheticPair(options.joints, 150, /*source_axes=*/false);
  // VMC and contacts need humanoids: the built-in cmu skeleton (onto unity for VMC, humanik for contacts).
  // So do the viewer's page characters, whose bones must map to move: cmu onto humanik.
  const bool onto_humanik = options.contacts || !options.viewer_characters.empty();
  const bool humanoid = options.vmc || onto_humanik;
  const Skeleton cmu = humanoid ? LoadCharacter("cmu", SkeletonOnly()).value().skeleton : Skeleton();
  const Skeleton humanik = onto_humanik ? LoadCharacter("humanik", SkeletonOnly()).value().skeleton : Skeleton();
  const Skeleton& source = humanoid ? cmu : pair.source;
  const Skeleton& target = onto_humanik ? humanik : pair.target;
  const size_t joints = source.size();
  if (onto_humanik) report.options.joints = joints;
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
  if (Status s = server_path.Start(options, source, target); !s) return s.error();
  server_path.RoundTrip(pose, nullptr);  // learn the answer's size for the relay
  report.request_bytes = server_path.frame().size();
  report.reply_bytes = server_path.reply_bytes();
  const std::vector<uint8_t> request(server_path.frame().begin(), server_path.frame().end());
  RelayPath relay_path;

  if ((options.viewer || options.contacts) && (options.busy_poll || options.to || options.vmc || (options.viewer && options.contacts))) {
    return MakeError("--viewer and --contacts each compare two servers of our own in blocking mode with native output");
  }
  // The second server: with a viewer, or with contacts on.
  ServerPath second_path;
  if (options.viewer || options.contacts) {
    const ServerPath::Extra extra = options.viewer ? ServerPath::Extra::kViewer : ServerPath::Extra::kContacts;
    if (Status s = second_path.Start(options, source, target, extra); !s) return s.error();
  }
  if (options.viewer_hold) {
    if (Status held = HoldUntilALine(second_path.viewer_url(), server_path, second_path, pose); !held) return held.error();
  }

  if (!options.sources.empty() && (options.busy_poll || options.to)) {
    return MakeError("--source compares servers of our own in blocking mode");
  }
  std::vector<std::unique_ptr<SourcePath>> source_paths;
  report.sources.resize(options.sources.size());
  for (size_t k = 0; k < options.sources.size(); ++k) {
    for (size_t before = 0; before < k; ++before) {
      if (options.sources[before] == options.sources[k]) return MakeError("--source names " + options.sources[k] + " twice");
    }
    Result<LatencySource> found = FindLatencySource(options.sources[k]);
    if (!found) return found.error();
    source_paths.push_back(std::make_unique<SourcePath>());
    if (Status s = source_paths.back()->Start(*found, kSourceTarget, report.sources[k]); !s) return s.error();
  }

  if (options.dds && (options.busy_poll || options.to || options.vmc)) {
    return MakeError("--dds compares servers of our own in blocking mode with native output");
  }
  DdsPath dds_path;
  if (options.dds) {
    if (Status s = dds_path.Start(source, pair.target); !s) return s.error();
  }

  if (!options.busy_poll) {
    // Blocking: every path up at once, frames taking turns between them: the server, the second server
    // (with a viewer or contacts on), each source, DDS, then the relay.
    if (Status s = relay_path.Start(relay_mode, report.reply_bytes); !s) return s.error();
    const uint64_t start = MonotonicNowNs() + 10'000'000;
    const uint64_t first_source = options.viewer || options.contacts ? 2 : 1;
    const uint64_t paths = first_source + source_paths.size() + (options.dds ? 1 : 0) + 1;
    for (uint64_t i = 0; i < warmup + frames; ++i) {
      wait(i, start);
      move(i);
      const bool counted = i >= warmup;
      // With more than two paths the order turns each round, so each path takes every place in a round.
      // A turn keeps the cyclic order: a path follows the same one every time but at a round's first frame.
      const uint64_t turn = paths > 2 ? (i + i / paths) % paths : i % paths;
      if (turn == 0) {
        server_path.RoundTrip(pose, counted ? &report : nullptr);
      } else if (turn + 1 == paths) {
        relay_path.RoundTrip(request, counted ? &report : nullptr);
      } else if (turn < first_source) {
        second_path.RoundTrip(pose, counted ? &report : nullptr);
      } else if (const size_t k = turn - first_source; k < source_paths.size()) {
        source_paths[k]->RoundTrip(counted ? &report.sources[k] : nullptr);
      } else {
        dds_path.RoundTrip(pose, counted ? &report : nullptr);
      }
    }
    second_path.ReportViewer(report);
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
      if (Status s = server_path.Start(options, source, target); !s) return s.error();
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

// A second server of ours beside the first, in the text: its round trips, then its round trip and server
// stage over the first's (`row` and `versus` name the lines, `with`/`without` the stage's two figures).
void AppendSecondServer(std::string& out, const char* row, const char* versus, const char* with, const char* without,
                        const PathLatency& path, const Quantiles& c, const Quantiles& cs, const Quantiles& s, const Quantiles& ss) {
  char line[512];
  std::snprintf(line, sizeof line, "  %-16s %8.2f %8.2f %8.2f %8.2f %8.2f %8" PRIu64 " %5" PRIu64 "\n", row, Us(c.p50), Us(c.p90),
                Us(c.p99), Us(c.p999), Us(c.max), path.sent, path.lost);
  out += line;
  std::snprintf(line, sizeof line, "  %-16s %8.3f %8.3f %8.3f %8.3f %8.3f   (round trip)\n", versus, Ratio(c.p50, s.p50),
                Ratio(c.p90, s.p90), Ratio(c.p99, s.p99), Ratio(c.p999, s.p999), Ratio(c.max, s.max));
  out += line;
  std::snprintf(line, sizeof line, "  %-16s %8.3f %8.3f %8.3f %8.3f %8.3f   (server stage: %.2f us p50 %s, %.2f us %s)\n", versus,
                Ratio(cs.p50, ss.p50), Ratio(cs.p90, ss.p90), Ratio(cs.p99, ss.p99), Ratio(cs.p999, ss.p999), Ratio(cs.max, ss.max),
                Us(cs.p50), with, Us(ss.p50), without);
  out += line;
}

}  // namespace

std::string FormatLatencyReport(const LatencyReport& r) {
  std::string out;
  char line[512];
  const Quantiles s = Of(r.server.round_trip), w = Of(r.raw.round_trip);
  std::string turns = "alternating server and raw relay";
  if (r.options.viewer || r.options.contacts || !r.sources.empty()) {
    turns = r.options.viewer ? "server, server with a viewer, " : r.options.contacts ? "server, server with contacts on, " : "server, ";
    for (const SourceLatency& x : r.sources) turns += x.system + " source, ";
    turns += "raw relay in turn";
  }
  if (r.options.dds) {
    turns = r.options.viewer ? "server, server with a viewer, " : "server, ";
    for (const SourceLatency& x : r.sources) turns += x.system + " source, ";
    turns += "DDS, raw relay in turn";
  }
  std::snprintf(line, sizeof line,
                "latency benchmark: %s, %.0f Hz (%s), %.1f s, %s mode\n"
                "  datagrams: %zu bytes in, %zu bytes out%s\n",
                r.options.vmc        ? "VMC out (cmu to the unity character, 55 bones)"
                : r.options.contacts || !r.options.viewer_characters.empty() ? "cmu onto humanik (31 joints onto 22)"
                                     : (std::to_string(r.options.joints) + " joints").c_str(),
                r.options.rate_hz, turns.c_str(),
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
    AppendSecondServer(out, "server + viewer", "viewer / none", "with", "without", r.with_viewer, v, vs, s, ss);
    std::snprintf(line, sizeof line, "  viewer: %" PRIu64 " frame messages composed, %" PRIu64 " sent to its page (%" PRIu64
                  " skipped), %" PRIu64 " bytes read by the page\n",
                  r.viewer_ticks, r.viewer_frames_sent, r.viewer_frames_skipped, r.page_bytes);
    out += line;
    if (!r.options.viewer_characters.empty()) {
      out += "  the page's characters (drawn as meshes; on both servers, destinations of the stream):";
      for (const std::string& file : r.options.viewer_characters) out += " " + file;
      out += "\n";
    }
  }
  const Quantiles c = Of(r.with_contacts.round_trip), cs = Of(r.with_contacts_stage);
  if (r.options.contacts) {
    AppendSecondServer(out, "server, contacts", "contacts / off", "on", "off", r.with_contacts, c, cs, s, ss);
  }
  if (r.options.dds) {
    const Quantiles d = Of(r.dds.round_trip), ds = Of(r.dds_stage), dout = Of(r.dds_out);
    out += "  DDS out: a second server of ours, destination dds (best effort, history 1), a DdsReader here\n";
    std::snprintf(line, sizeof line, "  dds              %8.2f %8.2f %8.2f %8.2f %8.2f %8" PRIu64 " %5" PRIu64 "   (round trip)\n", Us(d.p50),
                  Us(d.p90), Us(d.p99), Us(d.p999), Us(d.max), r.dds.sent, r.dds.lost);
    out += line;
    std::snprintf(line, sizeof line, "  dds / native     %8.3f %8.3f %8.3f %8.3f %8.3f   (round trip)\n", Ratio(d.p50, s.p50), Ratio(d.p90, s.p90),
                  Ratio(d.p99, s.p99), Ratio(d.p999, s.p999), Ratio(d.max, s.max));
    out += line;
    std::snprintf(line, sizeof line, "  dds stage        %8.2f %8.2f %8.2f %8.2f %8.2f   (receive -> ring; native server stage p50 %.2f)\n",
                  Us(ds.p50), Us(ds.p90), Us(ds.p99), Us(ds.p999), Us(ds.max), Us(Of(r.server_stage).p50));
    out += line;
    std::snprintf(line, sizeof line, "  dds out          %8.2f %8.2f %8.2f %8.2f %8.2f   (ring -> DDS thread -> dds_write -> reader)\n",
                  Us(dout.p50), Us(dout.p90), Us(dout.p99), Us(dout.p999), Us(dout.max));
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
  if (!r.sources.empty()) {
    const SourceLatency& first = r.sources.front();
    std::snprintf(line, sizeof line,
                  "  sources: a server of ours each, with the system's listener, fed by its emulator; TargetFrames onto %s (%zu joints)\n",
                  first.target.c_str(), first.target_joints);
    out += line;
    for (const SourceLatency& x : r.sources) {
      std::snprintf(line, sizeof line, "    %-12s stream \"%s\", %zu joints (%s), %zu datagram%s of %zu bytes in all per frame, answers %zu bytes\n",
                    x.system.c_str(), x.stream.c_str(), x.joints, x.character.c_str(), x.datagrams, x.datagrams == 1 ? "" : "s",
                    x.request_bytes, x.reply_bytes);
      out += line;
    }
    out += "  round trip (us)        p50      p90      p99    p99.9      max   frames  lost\n";
    for (const SourceLatency& x : r.sources) {
      const Quantiles q = Of(x.path.round_trip);
      std::snprintf(line, sizeof line, "  %-15s %8.2f %8.2f %8.2f %8.2f %8.2f %8" PRIu64 " %5" PRIu64 "\n", x.system.c_str(), Us(q.p50),
                    Us(q.p90), Us(q.p99), Us(q.p999), Us(q.max), x.path.sent, x.path.lost);
      out += line;
    }
    // Each protocol's server stage beside our own protocol's, from the same run.
    const bool native = !r.options.vmc;  // VMC out carries no timestamps: no native stage to compare with
    out += native ? "  server stage (us)      p50      p90      p99    p99.9      max   / native: p50      p99\n"
                  : "  server stage (us)      p50      p90      p99    p99.9      max\n";
    if (native) {
      std::snprintf(line, sizeof line, "  %-15s %8.2f %8.2f %8.2f %8.2f %8.2f   (%zu joints)\n", "native", Us(ss.p50), Us(ss.p90),
                    Us(ss.p99), Us(ss.p999), Us(ss.max), r.options.joints);
      out += line;
    }
    for (const SourceLatency& x : r.sources) {
      const Quantiles q = Of(x.server_stage);
      std::snprintf(line, sizeof line, "  %-15s %8.2f %8.2f %8.2f %8.2f %8.2f", x.system.c_str(), Us(q.p50), Us(q.p90), Us(q.p99),
                    Us(q.p999), Us(q.max));
      out += line;
      if (native) {
        std::snprintf(line, sizeof line, " %16.3f %8.3f", Ratio(q.p50, ss.p50), Ratio(q.p99, ss.p99));
        out += line;
      }
      out += "\n";
    }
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
    out += "\"viewer_characters\":" + std::to_string(r.options.viewer_characters.size()) + ",";
  }
  if (r.options.contacts) {
    out += "\"with_contacts\":" + QuantilesJson(c) + ",\"with_contacts_stage\":" + QuantilesJson(cs) + ",";
    std::snprintf(line, sizeof line,
                  "\"contacts_ratio\":{\"p50\":%.3f,\"p99\":%.3f,\"stage_p50\":%.3f,\"stage_p99\":%.3f},\"contacts\":{\"frames\":%" PRIu64
                  ",\"lost\":%" PRIu64 "},",
                  Ratio(c.p50, s.p50), Ratio(c.p99, s.p99), Ratio(cs.p50, ss.p50), Ratio(cs.p99, ss.p99), r.with_contacts.sent,
                  r.with_contacts.lost);
    out += line;
  }
  if (r.options.dds) {
    const Quantiles d = Of(r.dds.round_trip);
    out += "\"dds\":{\"round_trip\":" + QuantilesJson(d) + ",\"stage\":" + QuantilesJson(Of(r.dds_stage)) + ",\"out\":" +
           QuantilesJson(Of(r.dds_out)) + ",";
    std::snprintf(line, sizeof line, "\"over_native\":{\"p50\":%.3f,\"p99\":%.3f},\"frames\":%" PRIu64 ",\"lost\":%" PRIu64 "},",
                  Ratio(d.p50, s.p50), Ratio(d.p99, s.p99), r.dds.sent, r.dds.lost);
    out += line;
  }
  if (!r.sources.empty()) {
    out += "\"sources\":[";
    for (size_t k = 0; k < r.sources.size(); ++k) {
      const SourceLatency& x = r.sources[k];
      const Quantiles q = Of(x.server_stage);
      std::snprintf(line, sizeof line,
                    "%s{\"system\":\"%s\",\"stream\":\"%s\",\"character\":\"%s\",\"joints\":%zu,\"target\":\"%s\",\"target_joints\":%zu,"
                    "\"datagrams\":%zu,\"request_bytes\":%zu,\"reply_bytes\":%zu,",
                    k ? "," : "", x.system.c_str(), x.stream.c_str(), x.character.c_str(), x.joints, x.target.c_str(), x.target_joints,
                    x.datagrams, x.request_bytes, x.reply_bytes);
      out += line;
      out += "\"round_trip\":" + QuantilesJson(Of(x.path.round_trip)) + ",\"stages\":{\"network_in\":" + QuantilesJson(Of(x.network_in)) +
             ",\"server\":" + QuantilesJson(q) + ",\"network_out\":" + QuantilesJson(Of(x.network_out)) + "},";
      std::snprintf(line, sizeof line, "\"stage_over_native\":{\"p50\":%.3f,\"p99\":%.3f},\"frames\":%" PRIu64 ",\"lost\":%" PRIu64 "}",
                    Ratio(q.p50, ss.p50), Ratio(q.p99, ss.p99), x.path.sent, x.path.lost);
      out += line;
    }
    out += "],";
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
  const char* colours[] = {"#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};
  for (size_t k = 0; k < r.sources.size(); ++k) {
    chart.series.push_back({r.sources[k].system + " source", colours[k % std::size(colours)], curve(r.sources[k].path.round_trip)});
  }
  if (r.options.dds) chart.series.push_back({"dds", "#bcbd22", curve(r.dds.round_trip)});
  return WriteFile(path, RenderSvg(chart));
}

}  // namespace animera::bench
