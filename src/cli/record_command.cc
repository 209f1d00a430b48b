// SPDX-License-Identifier: MIT
#include <cstdio>

#include "cli/args.h"
#include "cli/commands.h"
#include "io/formats.h"
#include "base/text_reader.h"
#include "net/endpoint.h"
#include "tools/player.h"
#include "tools/recorder.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera record --out FILE --listen HOST:PORT [--interface IF] [--key FILE] [--duration S] [--quiet]\n"
    "       animera record --out FILE --subscribe HOST:PORT --stream NAME (--target FILE | --character NAME)\n"
    "                      [--preset P | --map FILE] [--no-align] [--delivery \"MODE ...\"] [--key FILE] [--duration S]\n"
    "                      [--quiet]\n"
    "\n"
    "Records every datagram as it arrives, with its arrival time (CLOCK_MONOTONIC), to a recording file\n"
    "(docs/tools.md) for `animera replay` and `animera dump`. Stops on SIGINT or SIGTERM, or after\n"
    "--duration; the file is written at least every 100 ms, so a recorder killed outright still leaves\n"
    "a file readable up to its last whole record. Any datagram is recorded: VMC (OSC) as well, e.g. from\n"
    "a server's --vmc-out or a VMC performer app; the report counts its frames (Blend/Apply). With\n"
    "--subscribe it says when the server has acknowledged the subscription (again after a restart):\n"
    "  record: subscribed (pending: the stream has not started)\n"
    "\n"
    "  --out FILE             the recording to write (replaced if it exists)\n"
    "  --listen HOST:PORT     bind this address and record whatever arrives (point a source at it); a\n"
    "                         multicast group (a server's multicast destination) is joined\n"
    "  --interface IF         with a group: join it on this interface only (default: every one up)\n"
    "  --subscribe HOST:PORT  subscribe to a server's subscriber port and record its acknowledgements\n"
    "                         and target frames; heartbeats keep the subscription alive\n"
    "  --stream NAME          the stream to subscribe to\n"
    "  --target FILE          the target character (a file or a built-in name), sent inline\n"
    "  --character NAME       instead of --target: a character of the server's (humanik, ipi, cmu, unity,\n"
    "                         ...); --rig is its older spelling\n"
    "  --preset SRC:TGT       naming families for the joint map (e.g. cmu:humanik)\n"
    "  --map FILE             a joint map file (`target = source` lines); default: automatic\n"
    "  --no-align             no rest-pose alignment\n"
    "  --delivery \"MODE ...\"  when frames go out and which pose each is (docs/timing.md): latest (the\n"
    "                         default), \"clock 90 [delay 1]\", \"predict 1\", each optionally ending in smooth\n"
    "  --key FILE             the shared key of the traffic (animera keygen): datagrams are recorded\n"
    "                         without their tag, those without a good one not at all (counted)\n"
    "  --duration S           stop after S seconds\n"
    "  --quiet                print nothing but errors\n";

}  // namespace

int RunRecord(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"out"}, {"listen"}, {"subscribe"}, {"stream"}, {"target"}, {"character"}, {"rig"},
                                            {"preset"}, {"map"}, {"no-align", false}, {"delivery"}, {"duration"}, {"key"}, {"interface"}, {"quiet", false},
                                            {"help", false}});
  if (!args) return Fail(args.message() + " (see animera record --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  if (!args->positional.empty()) return Fail("unexpected argument '" + args->positional[0] + "'", kExitUsage);
  if (!args->Has("out")) return Fail("--out is required (see animera record --help)", kExitUsage);
  if (args->Has("listen") == args->Has("subscribe")) {
    return Fail("give one of --listen and --subscribe (see animera record --help)", kExitUsage);
  }
  const bool subscribe = args->Has("subscribe");
  for (const char* option : {"stream", "target", "character", "rig", "preset", "map", "no-align", "delivery"}) {
    if (!subscribe && args->Has(option)) return Fail(std::string("--") + option + " goes with --subscribe", kExitUsage);
  }
  Result<std::optional<double>> duration = args->GetNumber("duration");
  if (!duration) return Fail(duration.message(), kExitUsage);
  if (duration->has_value() && !(**duration > 0)) return Fail("--duration must be positive", kExitUsage);

  tools::RecordOptions options;
  options.path = *args->Get("out");
  options.duration_seconds = duration->value_or(0);
  Result<std::optional<SharedKey>> key = KeyOption(*args);
  if (!key) return Fail(key.message(), kExitFailure);
  options.key = *key;
  const bool quiet = args->Has("quiet");
  if (!subscribe) {
    Result<net::Endpoint> listen = net::Endpoint::Parse(*args->Get("listen"));
    if (!listen) return Fail("--listen: " + listen.message(), kExitUsage);
    options.listen = *listen;
    options.interface = args->Get("interface").value_or("");
  } else {
    if (args->Has("interface")) return Fail("--interface goes with --listen", kExitUsage);
    Result<net::Endpoint> server = net::Endpoint::Parse(*args->Get("subscribe"));
    if (!server) return Fail("--subscribe: " + server.message(), kExitUsage);
    if (!args->Has("stream")) return Fail("--subscribe needs --stream", kExitUsage);
    const std::optional<std::string> character = args->Has("character") ? args->Get("character") : args->Get("rig");
    if (args->Has("character") && args->Has("rig")) return Fail("give --character (or --rig), not both", kExitUsage);
    if (args->Has("target") == character.has_value()) return Fail("--subscribe needs one of --target and --character", kExitUsage);
    if (args->Has("preset") && args->Has("map")) return Fail("give --preset or --map, not both", kExitUsage);
    options.server = *server;
    SubscriptionRequest& request = options.subscription;
    request.stream = *args->Get("stream");
    if (request.stream.empty()) return Fail("--stream: the stream name is empty", kExitUsage);
    options.description = "subscribe " + server->ToString() + " stream " + request.stream;
    if (const auto target = args->Get("target")) {
      Result<CharacterFile> skeleton = LoadCharacter(*target, SkeletonOnly());
      if (!skeleton) return Fail(skeleton.message(), kExitFailure);
      request.target = std::move(skeleton->skeleton);
      options.description += " target " + *target;
    } else {
      request.character = *character;
      options.description += " character " + request.character;
    }
    if (const auto preset = args->Get("preset")) {
      request.retarget.preset = *preset;
      options.description += " preset " + *preset;
    }
    if (const auto map = args->Get("map")) {
      Result<std::string> text = ReadFile(*map);
      if (!text) return Fail(text.message(), kExitFailure);
      request.retarget.joint_map = std::move(*text);
      options.description += " map " + *map;
    }
    if (args->Has("no-align")) {
      request.retarget.align_rest_pose = false;
      options.description += " no-align";
    }
    if (const auto delivery = args->Get("delivery")) {
      Result<timing::Delivery> d = timing::ParseDelivery(*delivery);
      if (!d) return Fail("--delivery: " + d.message(), kExitUsage);
      request.delivery = *d;
      options.description += " delivery " + timing::FormatDelivery(*d);
    }
  }

  if (!quiet) options.progress = stdout;
  Result<tools::Recorder> recorder = tools::Recorder::Open(std::move(options));
  if (!recorder) return Fail(recorder.message(), kExitFailure);
  if (!quiet) {
    if (subscribe) {
      std::printf("record: subscribing to stream '%s' at %s, writing %s\n", args->Get("stream")->c_str(),
                  args->Get("subscribe")->c_str(), args->Get("out")->c_str());
    } else {
      std::printf("record: listening on %s, writing %s\n", recorder->local_endpoint().ToString().c_str(),
                  args->Get("out")->c_str());
    }
    std::fflush(stdout);
  }
  const tools::RecordReport report = recorder->Run(tools::StopOnSignals());
  if (!quiet || !report.failure.empty()) std::printf("record: %s: %s\n", args->Get("out")->c_str(), report.Format().c_str());
  if (!report.failure.empty()) return Fail(report.failure, kExitFailure);
  return kExitOk;
}

}  // namespace animera::cli
