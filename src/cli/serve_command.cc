// SPDX-License-Identifier: MIT
#include <unistd.h>

#include <cstdio>

#include "cli/args.h"
#include "cli/commands.h"
#include "cli/server_flags.h"
#include "kernel/isa.h"
#include "protocols/registry/listeners.h"
#include "server/config.h"
#include "server/realtime.h"
#include "server/server.h"
#include "viewer/viewer.h"

namespace animera::cli {
namespace {

std::string Help() {
  return "usage: animera serve [--config FILE] [--LISTENER ADDRS...] [--FORMAT-out ADDRS...] [--duration SECONDS]\n"
         "                     [--key FILE] [--timecode \"RATE [drop]\"] [--viewer [HOST:]PORT] [--display | --no-display] [--quiet]\n"
         "                     [--busy-poll | --realtime-priority N | --normal-priority]\n"
         "\n"
         "Runs the live retargeting server. Sources send skeletons and frames to the ingress address; clients\n"
         "subscribe on the subscriber address and receive each frame retargeted to their own skeleton.\n"
         "With no configuration it listens on loopback (127.0.0.1 and ::1), ports 47800 (ingress) and 47801\n"
         "(subscribers), with the built-in characters. SIGINT/SIGTERM stop it; SIGHUP reloads --config.\n"
         "\n"
         "  --config FILE        server configuration (docs/server.md)\n" +
         ListenerFlagsHelp() + OutputFlagsHelp() +
         "  --key FILE           a shared key (animera keygen): datagrams of the keyed protocols without its tag\n"
         "                       are dropped, and all they send carries it (replaces the configuration's `key`)\n"
         "  --timecode \"RATE [drop]\"  every frame carries SMPTE timecode at RATE (23.976, 24, 25, 29.97, 30, 50,\n"
         "                       59.94, 60; drop: drop-frame at 29.97 and 59.94; replaces the configuration's\n"
         "                       `timecode`; docs/timing.md, Timecode)\n"
         "  --viewer [HOST:]PORT serve the web viewer there (host 127.0.0.1 unless given; port 0: any free\n"
         "                       port): source and target skeletons live, the stats, coverage and fidelity\n"
         "                       (docs/viewer.md)\n"
         "  --duration SECONDS   stop after this long\n"
         "  --display            the live stats line even when stderr is not a terminal\n"
         "  --no-display         no live stats line\n"
         "  --quiet              no startup report and no summary\n"
         "  --busy-poll          latency mode: spin on the sockets instead of sleeping (takes a whole core)\n"
         "  --realtime-priority N  run the event loop at real-time priority N (SCHED_FIFO, 1-99; default 10\n"
         "                       unless --busy-poll), so its wake-ups (frames, clock deliveries) come first on a\n"
         "                       busy machine; needs CAP_SYS_NICE or an rtprio limit (`ulimit -r`), else nice -10\n"
         "                       where RLIMIT_NICE allows it, else the usual priority, with one line saying so\n"
         "  --normal-priority    leave the event loop at the usual priority (no attempt, no note)\n";
}

}  // namespace

int RunServe(const std::vector<std::string>& arguments) {
  std::vector<OptionSpec> specs = {{"config"}, {"duration"}, {"key"}, {"timecode"}, {"viewer"}, {"display", false}, {"no-display", false},
                                   {"quiet", false}, {"busy-poll", false}, {"realtime-priority"}, {"normal-priority", false},
                                   {"help", false}};
  for (std::vector<OptionSpec> more : {ListenerFlagSpecs(), OutputFlagSpecs()}) specs.insert(specs.end(), more.begin(), more.end());
  Result<Args> args = ParseArgs(arguments, specs);
  if (!args) return Fail(args.message() + " (see animera serve --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", Help().c_str());
    return kExitOk;
  }
  if (!args->positional.empty()) return Fail("unexpected argument '" + args->positional[0] + "'", kExitUsage);
  Result<server::ServerConfig> config = args->Has("config") ? server::LoadServerConfig(*args->Get("config"))
                                                            : Result<server::ServerConfig>(server::DefaultServerConfig());
  if (!config) return Fail(config.message(), kExitFailure);
  if (Status s = ApplyListenerFlags(*args, *config); !s) return Fail(s.message(), kExitUsage);
  if (Status s = ApplyOutputFlags(*args, *config); !s) return Fail(s.message(), kExitUsage);
  Result<std::optional<SharedKey>> key = KeyOption(*args);
  if (!key) return Fail(key.message(), kExitFailure);
  if (*key) config->key = *key;
  if (Status s = ApplyTimecodeFlag(*args, *config); !s) return Fail(s.message(), kExitUsage);
  Result<std::optional<double>> duration = args->GetNumber("duration");
  if (!duration) return Fail(duration.message(), kExitUsage);
  Result<std::optional<double>> realtime = args->GetNumber("realtime-priority");
  if (!realtime) return Fail(realtime.message(), kExitUsage);
  if (*realtime && (**realtime < 1 || **realtime > 99 || **realtime != static_cast<int>(**realtime))) {
    return Fail("--realtime-priority: a whole number from 1 to 99", kExitUsage);
  }
  if (*realtime && args->Has("normal-priority")) {
    return Fail("--realtime-priority and --normal-priority: one or the other", kExitUsage);
  }
  if (*realtime && args->Has("busy-poll")) {
    return Fail("--realtime-priority and --busy-poll: a real-time thread that never sleeps is throttled by the kernel", kExitUsage);
  }

  std::optional<viewer::ViewerOptions> viewing;
  if (const auto address = args->Get("viewer")) {
    Result<net::Endpoint> e = viewer::ParseViewerAddress(*address);
    if (!e) return Fail("--viewer: " + e.message(), kExitUsage);
    viewing.emplace();
    viewing->address = *e;
    // The viewer serves what subscribers receive, so the same hosts may watch it.
    viewing->allow = config->allow_subscribers;
    // The characters loaded from glTF, GLB or VRM are drawn as their meshes (three.js's GLTFLoader
    // reads them), each file served read-only by the character's name; the rest (FBX too) as volumes.
    for (const auto& [name, file] : config->character_files) {
      if (file.format == "gltf") viewing->character_files.emplace_back(name, file.path);
    }
  }

  server::ServeOptions options;
  options.pose_board = viewing.has_value();
  options.config_path = args->Get("config").value_or("");
  options.display = args->Has("display") || (!args->Has("no-display") && isatty(STDERR_FILENO));
  options.summary = !args->Has("quiet");
  options.duration_seconds = duration->value_or(0);
  options.busy_poll = args->Has("busy-poll");
  // A blocking loop asks for real-time priority unless told not to; a busy one never does.
  const bool by_default = !*realtime && !options.busy_poll && !args->Has("normal-priority");
  options.realtime_priority = by_default ? server::kDefaultRealtimePriority : static_cast<int>(realtime->value_or(0));
  options.realtime_by_default = by_default;
  options.adjust = [flags = *args, key = *key](server::ServerConfig& reloaded) {
    if (key) reloaded.key = key;
    if (Status s = ApplyTimecodeFlag(flags, reloaded); !s) return s;
    return ApplyOutputFlags(flags, reloaded);
  };
  const bool quiet = args->Has("quiet");
  std::string characters, destinations;
  for (const auto& [name, skeleton] : config->characters) {
    characters += (characters.empty() ? "" : ", ") + name + " (" + std::to_string(skeleton->size()) + " joints)";
  }
  for (const engine::Destination& d : config->destinations) {
    destinations += std::string(destinations.empty() ? "" : ", ") + std::string(d.format->name) + " to " + d.address.ToString() +
               " (stream " + d.stream + ", character " + d.character + ")";
  }
  const std::string source = config->source;

  Result<std::unique_ptr<server::Server>> server = server::Server::Start(std::move(*config), options);
  if (!server) return Fail(server.message(), kExitFailure);
  Result<std::unique_ptr<viewer::Viewer>> view = std::unique_ptr<viewer::Viewer>();
  if (viewing) {
    view = viewer::Viewer::Of(**server, *viewing);
    if (!view) return Fail(view.message(), kExitFailure);
  }
  if (!quiet) {
    std::printf("animera serve: configuration %s\n", source.c_str());
    // One line per listener kind, in the registry's order: `  ingress 127.0.0.1:47800, [::1]:47800`.
    for (const ListenerKind& kind : ListenerKinds()) {
      std::string bound;
      for (const net::Endpoint& e : (*server)->Bound(kind.name)) bound += (bound.empty() ? "" : ", ") + e.ToString();
      if (!bound.empty()) std::printf("  %s %s\n", std::string(kind.name).c_str(), bound.c_str());
    }
    if (!destinations.empty()) std::printf("  destinations %s\n", destinations.c_str());
    if (*view) std::printf("  viewer %s\n", (*view)->Url().c_str());
    std::printf("  characters %s\n  kernel %s (%u lanes)\n", characters.c_str(), std::string(IsaName(BestIsa())).c_str(),
                LaneWidth(BestIsa()));
    std::fflush(stdout);
  }
  return (*server)->Run();
}

}  // namespace animera::cli
