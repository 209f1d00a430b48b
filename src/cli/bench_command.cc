// SPDX-License-Identifier: MIT
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <tuple>

#include "bench/fanout_bench.h"
#include "bench/flood_bench.h"
#include "bench/kernel_table.h"
#include "bench/latency_bench.h"
#include "bench/source_path.h"
#include "bench/throughput_bench.h"
#include "bench/timing_bench.h"
#include "bench/contacts_bench.h"
#include "cli/args.h"
#include "cli/commands.h"
#include "net/endpoint.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera bench kernel [--joints N] [--isa NAME] [--quick]\n"
    "       animera bench latency [--joints N] [--rate HZ] [--seconds S] [--busy-poll] [--vmc] [--viewer] [--contacts] [--to HOST:PORT]\n"
    "                             [--to-subscribers HOST:PORT] [--source SYSTEM[,SYSTEM...]] [--dds] [--svg FILE]\n"
    "                             [--viewer-characters FILE,...] [--viewer-hold]\n"
    "       animera bench throughput [--joints N] [--step-seconds S] [--quick] [--svg FILE]\n"
    "       animera bench throughput --to HOST:PORT [--rate FPS] [--seconds S] [--streams N] [--subscribers M] [--identical]\n"
    "       animera bench flood [--subscribes N] [--joints N] [--hosts N] [--rate HZ] [--seconds S] [--proven]\n"
    "                           [--realtime-priority N] [--clock HZ]\n"
    "       animera bench overload [--seconds S] [--joints N] [--sustained FPS]\n"
    "       animera bench timing [--arrivals RECORDING] [--record-seconds S] [--clock-seconds S] [--captures FILE,...]\n"
    "                            [--continuation GAIN] [--prediction-gain GAIN] [--seed N] [--quick]\n"
    "       animera bench contacts [--captures-dir DIR] [--blend S] [--quick]\n"
    "       animera bench fanout [--receivers N,N...] [--rate HZ] [--seconds S]\n"
    "\n"
    "Times the retarget kernel against a naive world-space implementation, a GLM quaternion loop and\n"
    "memcpy, side by side in one run, and the FMA bound of each ISA. The GLM loop and the kernel are\n"
    "timed once per ISA, each compiled for it. Prints a table, one row per ISA, then one JSON line.\n"
    "\n"
    "  --joints N    joints per skeleton (default 150)\n"
    "  --isa NAME    scalar|avx2|avx512: only this ISA (default: every one this CPU runs)\n"
    "  --quick       a short run, for smoke tests\n"
    "\n"
    "latency: round trips through the server (our own on loopback, or --to a running one) against a raw\n"
    "UDP relay doing no work, interleaved frame by frame; percentiles, their ratios, the server's stages\n"
    "and the output jitter. --busy-poll runs the server's latency mode against a busy-polling relay.\n"
    "--vmc: the server answers in VMC (the cmu skeleton retargeted onto the unity character, sent as\n"
    "OSC bundles to the benchmark as a destination); a round trip ends at the bundle holding Apply.\n"
    "--viewer: a second server of ours with the web viewer on and a page connected takes every third\n"
    "frame, so the two servers (viewer and none) are compared in one run. --viewer-characters: glTF\n"
    "files the page draws as meshes, each a destination of both servers (the source cmu, the\n"
    "subscription onto humanik); --viewer-hold: print the viewer's URL on stderr and measure after a\n"
    "line on stdin, so a browser can open it first (bench/latency_viewer_page.py).\n"
    "--contacts: both servers retarget the cmu skeleton onto humanik, the second with contacts on\n"
    "(docs/contacts.md), taking every third frame: contacts on beside off in one run.\n"
    "--source SYSTEM,...: each mocap system (a name of `animera play --as`, or vmc: a VMC performer)\n"
    "takes its turn too, through a server of ours with that system's listener, fed by its emulator and\n"
    "answering in TargetFrames onto humanik: each protocol's server stage beside our own protocol's.\n"
    "--dds: the DDS output takes its turn too: a server of ours with `destination dds`, read by a\n"
    "DdsReader in the benchmark (DDS settings from CYCLONEDDS_URI), beside the native subscription.\n"
    "Defaults: 150 joints, 1000 Hz, 5 s.\n"
    "\n"
    "throughput: the highest frame rate one pinned server core sustains with under 0.1% loss, against a\n"
    "raw batched relay on the same core; fan-out to 1, 4, 16, 64 subscribers (each its own retarget) and to\n"
    "16 and 64 identical subscribers (one shared output), 1, 4, 16 streams; and the peak resident memory of a\n"
    "server process serving 16 streams to 16 subscribers each. With --to: a fixed load on a running server\n"
    "(its subscribers port the next one), each subscriber its own character, or with --identical one\n"
    "character for all (one shared output).\n"
    "\n"
    "flood: a server process streaming a capture at 120 fps to one live subscriber, quiet for S seconds,\n"
    "then for S seconds under a flood of N Subscribes (default 1100) with inline skeletons of --joints\n"
    "joints (default 1024) from --hosts loopback addresses (default 100), each unanswered (forged), or with\n"
    "--proven each Challenge answered; the live subscriber's frames kept, largest gap and latency in both\n"
    "phases, and the server's resident memory. Default S: 3. --realtime-priority N: the server runs with\n"
    "`serve --realtime-priority N`. --clock HZ: each Subscribe asks for its own clock delivery at HZ.\n"
    "\n"
    "fanout: one stream to N receivers (default 1, 4, 16, 64) as N unicast destinations and as one\n"
    "multicast group on lo the N join, side by side: the server process's CPU per source frame (median\n"
    "of 1 s windows), datagrams and bytes on the wire per frame, and the worst receiver's share of\n"
    "frames. Defaults: 1000 Hz, 3 s per case.\n"
    "\n"
    "overload: the same live subscriber while a server process is offered twice the frame rate it\n"
    "sustains (the most it delivers in rising steps, or --sustained) for S seconds (default 60):\n"
    "frames kept, latency before, during and after, resident memory each second, and how soon after\n"
    "the overload latency recovers.\n"
    "\n"
    "contacts: CMU 01_01, 01_03 and Boxing_Toes onto humanik, humanik with longer and shorter legs and\n"
    "castle-game-engine-doc's avatar and knight when installed, rotation copy against --contacts on: foot\n"
    "skate, contact height error, floor penetration, bone-direction change outside the legs\n"
    "(docs/contacts.md).\n"
    "\n"
    "timing: each delivery mode (latest; clock with a delay of 0.25, 0.5, 1, 1.5 source frames; predict 0.5 and 1\n"
    "source frame, and auto; with and without smoothing) on the real captures 01_01, 01_03 and Boxing_Toes (or\n"
    "--captures FILE,FILE), under this machine's own arrival jitter (`animera play` recorded with\n"
    "`record --listen` for --record-seconds, default 10, or --arrivals RECORDING), a heavy-tailed model,\n"
    "1 % and 5 % loss and bursts of 5 lost frames, each also behind 10, 30 and 60 ms of network latency\n"
    "with jitter, sampled by display clocks of 60, 90 and 144 Hz: error\n"
    "against the true pose, steps, output jitter, latency; and the server's clock accuracy at each rate\n"
    "(--clock-seconds each, default 5): its blocking loop at the ordinary priority (serve --normal-priority),\n"
    "busy-polling, and at real-time priority 10 (serve's default) where this process may raise it. A table, the\n"
    "goals, then one JSON object. --continuation GAIN (0 to 1): the share of the speed the clock modes carry past\n"
    "the newest frame, instead of the server's (0.25); --prediction-gain GAIN (0 to 1): the share of their damped\n"
    "travel predictions carry (0.4).\n";

int RunThroughput(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"joints"}, {"step-seconds"}, {"quick", false}, {"svg"}, {"to"}, {"rate"},
                                            {"seconds"}, {"streams"}, {"subscribers"}, {"identical", false}, {"help", false}});
  if (!args) return Fail(args.message(), kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  if (const auto to = args->Get("to")) {
    // A fixed load on a running server, for system-call counts and memory measurements.
    Result<net::Endpoint> ingress = net::Endpoint::Parse(*to);
    if (!ingress) return Fail("--to: " + ingress.message(), kExitUsage);
    double numbers[5] = {150, 1000, 2, 1, 1};  // joints, rate, seconds, streams, subscribers
    const char* names[5] = {"joints", "rate", "seconds", "streams", "subscribers"};
    for (int i = 0; i < 5; ++i) {
      Result<std::optional<double>> v = args->GetNumber(names[i]);
      if (!v) return Fail(v.message(), kExitUsage);
      if (*v) numbers[i] = **v;
    }
    Result<bench::RatePoint> load = bench::OfferLoad(*ingress, ingress->WithPort(static_cast<uint16_t>(ingress->port() + 1)),
                                                     static_cast<size_t>(numbers[3]), static_cast<size_t>(numbers[4]),
                                                     static_cast<size_t>(numbers[0]), numbers[1], numbers[2], args->Has("identical"));
    if (!load) return Fail(load.message(), kExitFailure);
    std::printf("{\"benchmark\":\"load\",\"offered_fps\":%.0f,\"delivered_fps\":%.0f,\"loss\":%.5f}\n", load->offered,
                load->delivered, load->loss);
    return kExitOk;
  }
  bench::ThroughputBenchOptions options;
  Result<std::optional<double>> joints = args->GetNumber("joints"), step = args->GetNumber("step-seconds");
  if (!joints) return Fail(joints.message(), kExitUsage);
  if (!step) return Fail(step.message(), kExitUsage);
  if (*joints) options.joints = static_cast<size_t>(std::clamp(**joints, 1.0, 1024.0));
  if (*step) options.step_seconds = std::clamp(**step, 0.05, 60.0);
  if (args->Has("quick")) {
    options.quick = true;
    options.step_seconds = std::min(options.step_seconds, 0.1);
    options.fan_outs = {1, 4};
    options.identical_fan_outs = {4};
    options.stream_counts = {1, 4};
  }
  Result<bench::ThroughputReport> report = bench::RunThroughputBench(options);
  if (!report) return Fail(report.message(), kExitFailure);
  if (const auto svg = args->Get("svg")) {
    if (Status s = bench::WriteThroughputSvg(*svg, *report); !s) return Fail(s.message(), kExitFailure);
  }
  std::printf("%s", bench::FormatThroughputReport(*report).c_str());
  return kExitOk;
}

int RunFlood(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"subscribes"}, {"joints"}, {"hosts"}, {"rate"}, {"seconds"}, {"proven", false},
                                            {"realtime-priority"}, {"clock"}, {"help", false}});
  if (!args) return Fail(args.message(), kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  bench::FloodBenchOptions options;
  for (auto [name, lo, hi] : {std::tuple{"subscribes", 1.0, 10000.0}, std::tuple{"joints", 1.0, 1024.0},
                              std::tuple{"hosts", 1.0, 60000.0}, std::tuple{"rate", 1.0, 1000.0}, std::tuple{"seconds", 0.5, 600.0},
                              std::tuple{"realtime-priority", 1.0, 99.0}, std::tuple{"clock", 1.0, 1000.0}}) {
    Result<std::optional<double>> v = args->GetNumber(name);
    if (!v) return Fail(v.message(), kExitUsage);
    if (!*v) continue;
    if (**v < lo || **v > hi) return Fail(std::string("--") + name + " is out of range", kExitUsage);
    const std::string_view n = name;
    if (n == "subscribes") options.subscribes = static_cast<size_t>(**v);
    if (n == "joints") options.joints = static_cast<size_t>(**v);
    if (n == "hosts") options.hosts = static_cast<size_t>(**v);
    if (n == "rate") options.rate_hz = **v;
    if (n == "seconds") options.quiet_seconds = options.flood_seconds = **v;
    if (n == "realtime-priority") options.realtime_priority = static_cast<int>(**v);
    if (n == "clock") options.clock_hz = **v;
  }
  options.proven = args->Has("proven");
  Result<bench::FloodReport> report = bench::RunFloodBench(options);
  if (!report) return Fail(report.message(), kExitFailure);
  std::printf("%s", bench::FormatFloodReport(*report).c_str());
  return kExitOk;
}

int RunFanout(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"receivers"}, {"rate"}, {"seconds"}, {"help", false}});
  if (!args) return Fail(args.message(), kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  bench::FanoutBenchOptions options;
  if (const auto list = args->Get("receivers")) {
    options.receivers.clear();
    for (const std::string& item : SplitCommas(*list)) {
      const long n = std::strtol(item.c_str(), nullptr, 10);
      if (n < 1 || n > 256) return Fail("--receivers: each from 1 to 256, not '" + item + "'", kExitUsage);
      options.receivers.push_back(static_cast<size_t>(n));
    }
    if (options.receivers.empty()) return Fail("--receivers names no count", kExitUsage);
  }
  for (auto [name, lo, hi] : {std::tuple{"rate", 1.0, 10000.0}, std::tuple{"seconds", 1.0, 600.0}}) {
    Result<std::optional<double>> v = args->GetNumber(name);
    if (!v) return Fail(v.message(), kExitUsage);
    if (!*v) continue;
    if (**v < lo || **v > hi) return Fail(std::string("--") + name + " is out of range", kExitUsage);
    (std::string_view(name) == "rate" ? options.rate_hz : options.seconds) = **v;
  }
  Result<bench::FanoutReport> report = bench::RunFanoutBench(options);
  if (!report) return Fail(report.message(), kExitFailure);
  std::printf("%s", bench::FormatFanoutReport(*report).c_str());
  return kExitOk;
}

int RunOverload(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"seconds"}, {"joints"}, {"sustained"}, {"help", false}});
  if (!args) return Fail(args.message(), kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  bench::OverloadBenchOptions options;
  for (auto [name, lo, hi] : {std::tuple{"seconds", 1.0, 3600.0}, std::tuple{"joints", 1.0, 1024.0}, std::tuple{"sustained", 1.0, 1e7}}) {
    Result<std::optional<double>> v = args->GetNumber(name);
    if (!v) return Fail(v.message(), kExitUsage);
    if (!*v) continue;
    if (**v < lo || **v > hi) return Fail(std::string("--") + name + " is out of range", kExitUsage);
    const std::string_view n = name;
    if (n == "seconds") options.seconds = **v;
    if (n == "joints") options.joints = static_cast<size_t>(**v);
    if (n == "sustained") options.sustained_fps = **v;
  }
  Result<bench::OverloadReport> report = bench::RunOverloadBench(options);
  if (!report) return Fail(report.message(), kExitFailure);
  std::printf("%s", bench::FormatOverloadReport(*report).c_str());
  return kExitOk;
}

// --name's value into `out` when it is given: an error naming the option unless it is a number in [lo, hi].
Status NumberOption(const Args& args, const char* name, double lo, double hi, double& out) {
  Result<std::optional<double>> v = args.GetNumber(name);
  if (!v) return v.error();
  if (!*v) return Ok{};
  if (**v < lo || **v > hi) return MakeError(std::string("--") + name + " is out of range");
  out = **v;
  return Ok{};
}

int RunTiming(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"arrivals"}, {"record-seconds"}, {"clock-seconds"}, {"captures"}, {"seed"},
                                            {"continuation"}, {"prediction-gain"}, {"quick", false}, {"help", false}});
  if (!args) return Fail(args.message(), kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  bench::TimingBenchOptions options;
  double seed = options.seed;
  for (auto [name, lo, hi, out] : {std::tuple{"record-seconds", 2.0, 3600.0, &options.record_seconds},
                                   std::tuple{"clock-seconds", 0.1, 3600.0, &options.clock_seconds}, std::tuple{"seed", 0.0, 4e9, &seed},
                                   std::tuple{"continuation", 0.0, 1.0, &options.continuation_gain},
                                   std::tuple{"prediction-gain", 0.0, 1.0, &options.prediction_gain}}) {
    if (Status s = NumberOption(*args, name, lo, hi, *out); !s) return Fail(s.message(), kExitUsage);
  }
  options.seed = static_cast<uint32_t>(seed);
  options.arrivals = args->Get("arrivals").value_or("");
  if (const auto list = args->Get("captures")) {
    for (size_t at = 0; at <= list->size();) {
      const size_t comma = std::min(list->find(',', at), list->size());
      if (comma > at) options.captures.push_back(list->substr(at, comma - at));
      at = comma + 1;
    }
  }
  options.quick = args->Has("quick");
  Result<std::string> report = bench::RunTimingBench(options);
  if (!report) return Fail(report.message(), kExitFailure);
  std::printf("%s", report->c_str());
  return kExitOk;
}

int RunContacts(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"captures-dir"}, {"blend"}, {"quick", false}, {"help", false}});
  if (!args) return Fail(args.message(), kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  bench::ContactsBenchOptions options;
  options.capture_dir = args->Get("captures-dir").value_or(options.capture_dir);
  if (Status s = NumberOption(*args, "blend", 0.0, kMaxContactBlendSeconds, options.blend_seconds); !s) return Fail(s.message(), kExitUsage);
  options.quick = args->Has("quick");
  Result<std::string> report = bench::RunContactsBench(options);
  if (!report) return Fail(report.message(), kExitFailure);
  std::printf("%s", report->c_str());
  return kExitOk;
}

int RunLatency(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"joints"}, {"rate"}, {"seconds"}, {"busy-poll", false}, {"vmc", false}, {"to"},
                                            {"to-subscribers"}, {"svg"}, {"viewer", false}, {"viewer-characters"}, {"viewer-hold", false},
                                            {"source"}, {"contacts", false},
                                            {"dds", false}, {"help", false}});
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
  options.vmc = args->Has("vmc");
  options.viewer = args->Has("viewer");
  if (const auto files = args->Get("viewer-characters")) options.viewer_characters = SplitCommas(*files);
  options.viewer_hold = args->Has("viewer-hold");
  if ((!options.viewer_characters.empty() || options.viewer_hold) && !options.viewer) {
    return Fail("--viewer-characters and --viewer-hold go with --viewer", kExitUsage);
  }
  if (!options.viewer_characters.empty() && args->Has("joints")) {
    return Fail("--viewer-characters retargets the built-in cmu skeleton", kExitUsage);
  }
  options.contacts = args->Has("contacts");
  if (options.contacts && args->Has("joints")) return Fail("--contacts retargets the built-in cmu skeleton onto humanik", kExitUsage);
  options.dds = args->Has("dds");
  if (options.dds && (options.busy_poll || args->Has("to") || options.vmc)) {
    return Fail("--dds compares servers of our own in blocking mode with native output", kExitUsage);
  }
  if (options.vmc && (args->Has("to") || args->Has("joints"))) return Fail("--vmc measures our own server with its own skeletons", kExitUsage);
  for (auto [name, target] : {std::pair{"to", &options.to}, std::pair{"to-subscribers", &options.to_subscribers}}) {
    if (const auto text = args->Get(name)) {
      Result<net::Endpoint> e = net::Endpoint::Parse(*text);
      if (!e) return Fail("--" + std::string(name) + ": " + e.message(), kExitUsage);
      *target = *e;
    }
  }
  if (const auto list = args->Get("source")) {
    for (size_t at = 0; at <= list->size();) {
      const size_t comma = std::min(list->find(',', at), list->size());
      if (comma > at) options.sources.push_back(list->substr(at, comma - at));
      at = comma + 1;
    }
    if (options.sources.empty()) return Fail("--source names no system", kExitUsage);
    for (const std::string& name : options.sources) {
      if (Result<bench::LatencySource> found = bench::FindLatencySource(name); !found) return Fail("--source: " + found.message(), kExitUsage);
    }
    if (options.busy_poll || options.to) return Fail("--source compares servers of our own in blocking mode", kExitUsage);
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
  if (arguments[0] == "throughput") return RunThroughput({arguments.begin() + 1, arguments.end()});
  if (arguments[0] == "flood") return RunFlood({arguments.begin() + 1, arguments.end()});
  if (arguments[0] == "overload") return RunOverload({arguments.begin() + 1, arguments.end()});
  if (arguments[0] == "fanout") return RunFanout({arguments.begin() + 1, arguments.end()});
  if (arguments[0] == "timing") return RunTiming({arguments.begin() + 1, arguments.end()});
  if (arguments[0] == "contacts") return RunContacts({arguments.begin() + 1, arguments.end()});
  if (arguments[0] != "kernel") return Fail("unknown benchmark '" + arguments[0] + "' (see animera bench --help)", kExitUsage);
  Result<Args> args = ParseArgs({arguments.begin() + 1, arguments.end()}, {{"joints"}, {"isa"}, {"quick", false}, {"help", false}});
  if (!args) return Fail(args.message(), kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  bench::KernelComparisonOptions options;
  options.isas = SupportedIsas();
  Result<std::optional<double>> joints = args->GetNumber("joints");
  if (!joints) return Fail(joints.message(), kExitUsage);
  if (*joints) {
    if (**joints < 1 || **joints > 100000) return Fail("--joints must be between 1 and 100000", kExitUsage);
    options.joints = static_cast<size_t>(**joints);
  }
  if (const auto name = args->Get("isa")) {
    const std::optional<Isa> isa = ParseIsa(*name);
    if (!isa || !IsaSupported(*isa)) return Fail("--isa: '" + *name + "' is not a backend this CPU runs", kExitUsage);
    options.isas = {*isa};
  }
  if (args->Has("quick")) options.rounds = 3, options.round_seconds = 0.002;
  std::printf("%s", bench::FormatKernelComparison(bench::CompareKernels(options)).c_str());
  return kExitOk;
}

}  // namespace animera::cli
