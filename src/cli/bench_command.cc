// SPDX-License-Identifier: MIT
#include <cstdio>
#include <tuple>

#include "cli/args.h"
#include "cli/commands.h"
#include "kernel_table.h"
#include "latency_bench.h"
#include "net/endpoint.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera bench kernel [--joints N] [--isa NAME] [--quick]\n"
    "       animera bench latency [--joints N] [--rate HZ] [--seconds S] [--busy-poll] [--to HOST:PORT]\n"
    "                             [--to-subscribers HOST:PORT] [--svg FILE]\n"
    "\n"
    "Times the retarget kernel against a naive world-space implementation, a GLM quaternion loop and\n"
    "memcpy, side by side in one run, and the FMA bound of the ISA. Prints a table, then one JSON line.\n"
    "\n"
    "  --joints N    joints per skeleton (default 150)\n"
    "  --isa NAME    scalar|avx2|avx512 (default: the best this CPU runs)\n"
    "  --quick       a short run, for smoke tests\n"
    "\n"
    "latency: round trips through the server (our own on loopback, or --to a running one) against a raw\n"
    "UDP relay doing no work, interleaved frame by frame; percentiles, their ratios, the server's stages\n"
    "and the output jitter. --busy-poll runs the server's latency mode against a busy-polling relay.\n"
    "Defaults: 150 joints, 1000 Hz, 5 s.\n";

int RunLatency(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"joints"}, {"rate"}, {"seconds"}, {"busy-poll", false}, {"to"},
                                            {"to-subscribers"}, {"svg"}, {"help", false}});
  if (!args) return Fail(args.message(), kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  bench::LatencyBenchOptions options;
  for (auto [name, field, lo, hi] : {std::tuple{"joints", 0, 1.0, 1024.0}, std::tuple{"rate", 1, 1.0, 100000.0},
                                     std::tuple{"seconds", 2, 0.1, 3600.0}}) {
    Result<std::optional<double>> v = args->GetNumber(name);
    if (!v) return Fail(v.message(), kExitUsage);
    if (!*v) continue;
    if (**v < lo || **v > hi) return Fail(std::string("--") + name + " is out of range", kExitUsage);
    if (field == 0) options.joints = static_cast<size_t>(**v);
    if (field == 1) options.rate_hz = **v;
    if (field == 2) options.seconds = **v;
  }
  options.busy_poll = args->Has("busy-poll");
  for (auto [name, target] : {std::pair{"to", &options.to}, std::pair{"to-subscribers", &options.to_subscribers}}) {
    if (const auto text = args->Get(name)) {
      Result<net::Endpoint> e = net::Endpoint::Parse(*text);
      if (!e) return Fail("--" + std::string(name) + ": " + e.message(), kExitUsage);
      *target = *e;
    }
  }
  options.svg_path = args->Get("svg").value_or("");
  Result<bench::LatencyReport> report = bench::RunLatencyBench(options);
  if (!report) return Fail(report.message(), kExitFailure);
  if (!options.svg_path.empty()) {
    if (Status s = bench::WriteLatencySvg(options.svg_path, *report); !s) return Fail(s.message(), kExitFailure);
  }
  std::printf("%s", bench::FormatLatencyReport(*report).c_str());
  return kExitOk;
}

}  // namespace

int RunBench(const std::vector<std::string>& arguments) {
  if (arguments.empty() || arguments[0] == "--help") {
    std::printf("%s", kHelp);
    return arguments.empty() ? kExitUsage : kExitOk;
  }
  if (arguments[0] == "latency") return RunLatency({arguments.begin() + 1, arguments.end()});
  if (arguments[0] != "kernel") return Fail("unknown benchmark '" + arguments[0] + "' (see animera bench --help)", kExitUsage);
  Result<Args> args = ParseArgs({arguments.begin() + 1, arguments.end()}, {{"joints"}, {"isa"}, {"quick", false}, {"help", false}});
  if (!args) return Fail(args.message(), kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  bench::KernelComparisonOptions options;
  options.isa = BestIsa();
  Result<std::optional<double>> joints = args->GetNumber("joints");
  if (!joints) return Fail(joints.message(), kExitUsage);
  if (*joints) {
    if (**joints < 1 || **joints > 100000) return Fail("--joints must be between 1 and 100000", kExitUsage);
    options.joints = static_cast<size_t>(**joints);
  }
  if (const auto name = args->Get("isa")) {
    const std::optional<Isa> isa = ParseIsa(*name);
    if (!isa || !IsaSupported(*isa)) return Fail("--isa: '" + *name + "' is not a backend this CPU runs", kExitUsage);
    options.isa = *isa;
  }
  if (args->Has("quick")) options.rounds = 3, options.round_seconds = 0.002;
  std::printf("%s", bench::FormatKernelComparison(bench::CompareKernels(options)).c_str());
  return kExitOk;
}

}  // namespace animera::cli
