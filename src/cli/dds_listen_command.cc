// SPDX-License-Identifier: MIT
#include <cmath>
#include <cstdio>

#include "cli/args.h"
#include "cli/commands.h"
#include "tools/dds_listen.h"
#include "tools/player.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera dds-listen --topic T [--domain D] [--qos reliable|best-effort] [--samples N] [--duration S]\n"
    "                          [--csv] [--quiet]\n"
    "\n"
    "Joins a DDS domain and takes the Pose samples (protocol/pose.idl) of a topic, as a server's\n"
    "`destination dds topic T ...` publishes them, finding its writers by DDS's own discovery (Cyclone DDS\n"
    "reads its network settings from the file CYCLONEDDS_URI names). Prints one line per sample:\n"
    "  sample 2: '01_01' on 'humanik' seq 12 session 0x025e1d7d625fdeb8, generation 1, 22 joints, root joint 0; ...\n"
    "with the pose, receive, send and arrival times after the capture; with --csv, one row per joint per\n"
    "sample:\n"
    "  sample,joint,qx,qy,qz,qw,px,py,pz,sequence,capture_time_ns,pose_time_ns,server_receive_time_ns,\n"
    "  server_send_time_ns,arrival_ns,stream,character,session,generation\n"
    "(docs/tools.md). Says on stderr when it has found the topic's first writer (samples a best-effort\n"
    "writer sends before that reach no one). Stops after --samples, after --duration, or on SIGINT or\n"
    "SIGTERM, then says on stderr how many samples it took.\n"
    "\n"
    "options:\n"
    "  --topic T        the topic (a destination's `topic`)\n"
    "  --domain D       the DDS domain, 0 to 232 (default 0)\n"
    "  --qos Q          best-effort (default; matches either kind of writer) or reliable\n"
    "  --samples N      stop after N samples\n"
    "  --duration S     stop after S seconds\n"
    "  --csv            the samples as CSV rows instead of lines\n"
    "  --quiet          neither the line when a writer is found nor the summary at the end\n";

}  // namespace

int RunDdsListen(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"topic"}, {"domain"}, {"qos"}, {"samples"}, {"duration"}, {"csv", false},
                                            {"quiet", false}, {"help", false}});
  if (!args) return Fail(args.message() + " (see animera dds-listen --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  if (!args->positional.empty()) return Fail("unexpected argument '" + args->positional[0] + "'", kExitUsage);
  tools::DdsListenOptions options;
  options.reader.topic = args->Get("topic").value_or("");
  if (options.reader.topic.empty()) return Fail("dds-listen needs --topic (see animera dds-listen --help)", kExitUsage);
  const std::string qos = args->Get("qos").value_or("best-effort");
  if (qos != "best-effort" && qos != "reliable") return Fail("--qos expects reliable or best-effort", kExitUsage);
  options.reader.reliable = qos == "reliable";
  // Every sample, not the newest: a listener that falls behind while it writes keeps up to 8.5 s of
  // them at 120 Hz.
  options.reader.history = 1024;
  Result<std::optional<double>> domain = args->GetNumber("domain");
  Result<std::optional<double>> samples = args->GetNumber("samples");
  Result<std::optional<double>> duration = args->GetNumber("duration");
  for (const auto* n : {&domain, &samples, &duration}) {
    if (!*n) return Fail(n->message(), kExitUsage);
  }
  if (domain->has_value() && (!(**domain >= 0 && **domain <= 232) || std::floor(**domain) != **domain)) {
    return Fail("--domain expects a whole number from 0 to 232", kExitUsage);
  }
  if (samples->has_value() && (!(**samples >= 1) || std::floor(**samples) != **samples)) {
    return Fail("--samples expects a whole number, at least 1", kExitUsage);
  }
  if (duration->has_value() && !(**duration > 0)) return Fail("--duration must be positive", kExitUsage);
  options.reader.domain = static_cast<uint32_t>(domain->value_or(0));
  options.max_samples = static_cast<uint64_t>(samples->value_or(0));
  options.duration_ns = static_cast<uint64_t>(duration->value_or(0) * 1e9);
  options.csv = args->Has("csv");
  if (!args->Has("quiet")) options.progress = stderr;

  Result<tools::DdsListenReport> report = tools::DdsListen(options, stdout, tools::StopOnSignals());
  if (!report) return Fail(report.message(), kExitFailure);
  if (std::fflush(stdout) != 0 || std::ferror(stdout)) return Fail("dds-listen: cannot write the output", kExitFailure);
  if (!args->Has("quiet")) std::fprintf(stderr, "dds-listen: %s\n", report->Format(options).c_str());
  return kExitOk;
}

}  // namespace animera::cli
