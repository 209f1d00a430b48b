// SPDX-License-Identifier: MIT
#include <unistd.h>

#include <cstdio>

#include "cli/args.h"
#include "cli/commands.h"
#include "kernel/isa.h"
#include "server/config.h"
#include "server/server.h"
#include "viewer/viewer.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera serve [--config FILE] [--ingress ADDRS] [--subscribers ADDRS] [--duration SECONDS]\n"
    "                     [--vmc-out ADDRS [--vmc-character NAME] [--vmc-stream NAME]] [--vmc-in ADDRS]\n"
    "                     [--key FILE] [--viewer [HOST:]PORT] [--display | --no-display] [--quiet]\n"
    "                     [--busy-poll | --realtime-priority N]\n"
    "\n"
    "Runs the live retargeting server. Sources send skeletons and frames to the ingress address; clients\n"
    "subscribe on the subscriber address and receive each frame retargeted to their own skeleton.\n"
    "With no configuration it listens on loopback (127.0.0.1 and ::1), ports 47800 (ingress) and 47801\n"
    "(subscribers), with the built-in characters. SIGINT/SIGTERM stop it; SIGHUP reloads --config.\n"
    "\n"
    "  --config FILE        server configuration (docs/server.md)\n"
    "  --ingress ADDRS      comma-separated host:port list, replacing the configuration's\n"
    "  --subscribers ADDRS  the same for the subscriber port\n"
    "  --vmc-out ADDRS      send every frame as VMC (OSC) to these receivers, HOST[:PORT] (port 39539 by\n"
    "                       default): EVMC4U in Unity, VMC4UE or VMCLiveLink in Unreal (docs/vmc.md)\n"
    "  --vmc-character NAME the character sent over VMC (default: unity, VRM's normalised humanoid)\n"
    "  --vmc-stream NAME    the stream sent over VMC (default: every stream)\n"
    "  --vmc-in ADDRS       listen for VMC performers (apps that send VMC) on HOST[:PORT]; each sender\n"
    "                       is a stream named vmc:ADDRESS:PORT\n"
    "  --key FILE           a shared key (animera keygen): native datagrams without its tag are dropped,\n"
    "                       and all that leaves carries it (replaces the configuration's `key`)\n"
    "  --viewer [HOST:]PORT serve the web viewer there (host 127.0.0.1 unless given; port 0: any free\n"
    "                       port): source and target skeletons live, the stats, coverage and fidelity\n"
    "                       (docs/viewer.md)\n"
    "  --duration SECONDS   stop after this long\n"
    "  --display            the live stats line even when stderr is not a terminal\n"
    "  --no-display         no live stats line\n"
    "  --quiet              no startup report and no summary\n"
    "  --busy-poll          latency mode: spin on the sockets instead of sleeping (takes a whole core)\n"
    "  --realtime-priority N  run the event loop at real-time priority N (SCHED_FIFO, 1-99), so its\n"
    "                       wake-ups (frames, clock deliveries) come first on a busy machine; needs\n"
    "                       CAP_SYS_NICE or an rtprio limit, else a warning and the usual priority\n";

// --vmc-out, --vmc-character, --vmc-stream and --vmc-in, onto the configuration.
Status AddVmc(const Args& args, server::ServerConfig& config) {
  if ((args.Has("vmc-character") || args.Has("vmc-stream")) && !args.Has("vmc-out")) {
    return MakeError("--vmc-character and --vmc-stream go with --vmc-out");
  }
  if (const auto out = args.Get("vmc-out")) {
    const std::string character = args.Get("vmc-character").value_or("unity");
    if (!config.characters.count(character)) return MakeError("--vmc-character: no character named '" + character + "'");
    for (const std::string& text : SplitCommas(*out)) {
      Result<net::Endpoint> address = server::ParseVmcAddress(text);
      if (!address) return MakeError("--vmc-out: " + address.message());
      engine::Destination d;
      d.address = *address;
      d.stream = args.Get("vmc-stream").value_or(engine::kEveryStream);
      d.character = character;
      d.format = OutputFormat::kVmc;
      config.destinations.push_back(std::move(d));
    }
  }
  if (const auto in = args.Get("vmc-in")) {
    for (const std::string& text : SplitCommas(*in)) {
      Result<net::Endpoint> address = server::ParseVmcAddress(text);
      if (!address) return MakeError("--vmc-in: " + address.message());
      config.vmc.push_back({address->ToString(), "", nullptr});
    }
  }
  return Ok{};
}

}  // namespace

int RunServe(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"config"}, {"ingress"}, {"subscribers"}, {"duration"}, {"vmc-out"}, {"vmc-character"},
                                            {"vmc-stream"}, {"vmc-in"}, {"key"}, {"viewer"}, {"display", false}, {"no-display", false},
                                            {"quiet", false}, {"busy-poll", false}, {"realtime-priority"}, {"help", false}});
  if (!args) return Fail(args.message() + " (see animera serve --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  if (!args->positional.empty()) return Fail("unexpected argument '" + args->positional[0] + "'", kExitUsage);
  Result<server::ServerConfig> config = args->Has("config") ? server::LoadServerConfig(*args->Get("config"))
                                                            : Result<server::ServerConfig>(server::DefaultServerConfig());
  if (!config) return Fail(config.message(), kExitFailure);
  for (const char* name : {"ingress", "subscribers"}) {
    const auto list = args->Get(name);
    if (!list) continue;
    for (const std::string& address : SplitCommas(*list)) {
      if (Result<net::Endpoint> e = net::Endpoint::Parse(address); !e) return Fail("--" + std::string(name) + ": " + e.message(), kExitUsage);
    }
    (std::string_view(name) == "ingress" ? config->ingress : config->subscribers) = SplitCommas(*list);
  }
  if (Status s = AddVmc(*args, *config); !s) return Fail(s.message(), kExitUsage);
  Result<std::optional<SharedKey>> key = KeyOption(*args);
  if (!key) return Fail(key.message(), kExitFailure);
  if (*key) config->key = *key;
  Result<std::optional<double>> duration = args->GetNumber("duration");
  if (!duration) return Fail(duration.message(), kExitUsage);
  Result<std::optional<double>> realtime = args->GetNumber("realtime-priority");
  if (!realtime) return Fail(realtime.message(), kExitUsage);
  if (*realtime && (**realtime < 1 || **realtime > 99 || **realtime != static_cast<int>(**realtime))) {
    return Fail("--realtime-priority: a whole number from 1 to 99", kExitUsage);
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
  }

  server::ServeOptions options;
  options.pose_board = viewing.has_value();
  options.config_path = args->Get("config").value_or("");
  options.display = args->Has("display") || (!args->Has("no-display") && isatty(STDERR_FILENO));
  options.summary = !args->Has("quiet");
  options.duration_seconds = duration->value_or(0);
  options.busy_poll = args->Has("busy-poll");
  options.realtime_priority = static_cast<int>(realtime->value_or(0));
  options.adjust = [vmc = *args, key = *key](server::ServerConfig& reloaded) {
    if (key) reloaded.key = key;
    return AddVmc(vmc, reloaded);
  };
  const bool quiet = args->Has("quiet");
  std::string characters, vmc_out;
  for (const auto& [name, skeleton] : config->characters) {
    characters += (characters.empty() ? "" : ", ") + name + " (" + std::to_string(skeleton->size()) + " joints)";
  }
  for (const engine::Destination& d : config->destinations) {
    vmc_out += std::string(vmc_out.empty() ? "" : ", ") + OutputFormatName(d.format).data() + " to " + d.address.ToString() +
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
    std::string ingress, subscribers, vmc_in;
    for (const auto& e : (*server)->ingress()) ingress += (ingress.empty() ? "" : ", ") + e.ToString();
    for (const auto& e : (*server)->subscribers()) subscribers += (subscribers.empty() ? "" : ", ") + e.ToString();
    for (const auto& e : (*server)->vmc()) vmc_in += (vmc_in.empty() ? "" : ", ") + e.ToString();
    std::printf("animera serve: configuration %s\n  ingress %s\n  subscribers %s\n", source.c_str(), ingress.c_str(),
                subscribers.c_str());
    if (!vmc_in.empty()) std::printf("  vmc in %s\n", vmc_in.c_str());
    if (!vmc_out.empty()) std::printf("  destinations %s\n", vmc_out.c_str());
    if (*view) std::printf("  viewer %s\n", (*view)->Url().c_str());
    std::printf("  characters %s\n  kernel %s (%u lanes)\n", characters.c_str(), std::string(IsaName(BestIsa())).c_str(),
                LaneWidth(BestIsa()));
    std::fflush(stdout);
  }
  return (*server)->Run();
}

}  // namespace animera::cli
