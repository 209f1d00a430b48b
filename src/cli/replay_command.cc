// SPDX-License-Identifier: MIT
#include <cstdio>

#include "cli/args.h"
#include "cli/commands.h"
#include "net/endpoint.h"
#include "tools/player.h"
#include "tools/replayer.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera replay FILE --to HOST:PORT [--speed X] [--loop] [--from SECONDS] [--until SECONDS]\n"
    "                      [--exact] [--key FILE] [--spin-us N] [--quiet]\n"
    "\n"
    "Sends a recording's datagrams (from `animera record`) again, in order, keeping the recorded\n"
    "intervals, and prints how far the send intervals strayed from them (p50/p99/max).\n"
    "Each pass (each run, each --loop) is a new run of the recorded sources: SourceFrames and\n"
    "SkeletonAnnouncements go out with a new random session (sequences and everything else as\n"
    "recorded), so a server that has seen them before takes them as a restarted source instead of\n"
    "dropping them as stale. Everything else (VMC bundles, TargetFrames, acks) goes out byte for byte.\n"
    "A damaged record is skipped (reading resumes at the next whole one) and a cut-short tail ends the\n"
    "replay; either is reported and the exit code is 1.\n"
    "\n"
    "  --to HOST:PORT     where to send (a server's ingress port for a source recording, a client's\n"
    "                     port for a subscription recording, a VMC receiver for a recording of VMC)\n"
    "  --speed X          X times as fast as recorded\n"
    "  --loop             start again at the end, until interrupted\n"
    "  --from SECONDS     skip the records earlier than this after the first record\n"
    "  --until SECONDS    stop at the records later than this after the first record\n"
    "  --exact            send every datagram byte for byte, source sessions included (a server that\n"
    "                     has seen them drops the frames as stale)\n"
    "  --key FILE         the server's shared key (animera keygen): native datagrams leave tagged\n"
    "  --spin-us N        spin this long before each send instead of sleeping (default 200); more\n"
    "                     costs CPU and removes the scheduler's late wake-ups from the timing\n"
    "  --quiet            print nothing but errors\n";

}  // namespace

int RunReplay(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"to"}, {"speed"}, {"loop", false}, {"from"}, {"until"}, {"quiet", false},
                                            {"exact", false}, {"key"}, {"spin-us"}, {"help", false}});
  if (!args) return Fail(args.message() + " (see animera replay --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  if (args->positional.size() != 1) {
    return Fail(args->positional.empty() ? "replay needs a recording (see animera replay --help)"
                                         : "unexpected argument '" + args->positional[1] + "'",
                kExitUsage);
  }
  if (!args->Has("to")) return Fail("--to is required (see animera replay --help)", kExitUsage);
  Result<net::Endpoint> to = net::Endpoint::Parse(*args->Get("to"));
  if (!to) return Fail("--to: " + to.message(), kExitUsage);
  tools::ReplayOptions options;
  options.destination = *to;
  options.loop = args->Has("loop");
  options.exact = args->Has("exact");
  Result<std::optional<SharedKey>> key = KeyOption(*args);
  if (!key) return Fail(key.message(), kExitFailure);
  options.key = *key;
  Result<std::optional<double>> speed = args->GetNumber("speed");
  Result<std::optional<double>> from = args->GetNumber("from");
  Result<std::optional<double>> until = args->GetNumber("until");
  Result<std::optional<double>> spin = args->GetNumber("spin-us");
  for (const auto* n : {&speed, &from, &until, &spin}) {
    if (!*n) return Fail(n->message(), kExitUsage);
  }
  if (speed->has_value() && !(**speed > 0)) return Fail("--speed must be positive", kExitUsage);
  if (from->has_value() && !(**from >= 0)) return Fail("--from must be 0 or more", kExitUsage);
  if (until->has_value() && !(**until >= from->value_or(0))) return Fail("--until must not be before --from", kExitUsage);
  options.speed = speed->value_or(1);
  options.from_seconds = from->value_or(0);
  options.until_seconds = *until;
  if (spin->has_value()) {
    if (!(**spin >= 0 && **spin <= 1e6)) return Fail("--spin-us must be between 0 and 1000000", kExitUsage);
    options.spin_ns = static_cast<uint64_t>(**spin * 1e3);
  }
  const bool quiet = args->Has("quiet");
  const std::string& file = args->positional[0];

  if (!quiet) {
    std::printf("replay: %s to %s\n", file.c_str(), options.destination.ToString().c_str());
    std::fflush(stdout);
  }
  Result<tools::ReplayReport> report = tools::Replay(file, options, tools::StopOnSignals());
  if (!report) return Fail(report.message(), kExitFailure);
  for (const std::string& p : report->problems) std::fprintf(stderr, "animera: %s\n", p.c_str());
  if (!quiet) std::printf("replay: %s\n", report->Format().c_str());
  if (report->lost) return Fail(file + ": part of the recording could not be replayed (see above)", kExitFailure);
  return kExitOk;
}

}  // namespace animera::cli
