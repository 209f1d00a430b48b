// SPDX-License-Identifier: MIT
#include <unistd.h>

#include <cstdio>

#include "cli/args.h"
#include "cli/commands.h"
#include "kernel/isa.h"
#include "server/server.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera serve [--config FILE] [--ingress ADDRS] [--subscribers ADDRS] [--duration SECONDS]\n"
    "                     [--display | --no-display] [--quiet] [--busy-poll]\n"
    "\n"
    "Runs the live retargeting server. Sources send skeletons and frames to the ingress address; clients\n"
    "subscribe on the subscriber address and receive each frame retargeted to their own skeleton.\n"
    "With no configuration it listens on loopback (127.0.0.1 and ::1), ports 47800 (ingress) and 47801\n"
    "(subscribers), with the built-in rigs. SIGINT/SIGTERM stop it; SIGHUP reloads --config.\n"
    "\n"
    "  --config FILE        server configuration (docs/server.md)\n"
    "  --ingress ADDRS      comma-separated host:port list, replacing the configuration's\n"
    "  --subscribers ADDRS  the same for the subscriber port\n"
    "  --duration SECONDS   stop after this long\n"
    "  --display            the live stats line even when stderr is not a terminal\n"
    "  --no-display         no live stats line\n"
    "  --quiet              no startup report and no summary\n"
    "  --busy-poll          latency mode: spin on the sockets instead of sleeping (takes a whole core)\n";

std::vector<std::string> SplitCommas(const std::string& text) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t end = std::min(text.find(',', start), text.size());
    if (end > start) out.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return out;
}

}  // namespace

int RunServe(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"config"}, {"ingress"}, {"subscribers"}, {"duration"}, {"display", false},
                                            {"no-display", false}, {"quiet", false}, {"busy-poll", false}, {"help", false}});
  if (!args) return Fail(args.message() + " (see animera serve --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  if (!args->positional.empty()) return Fail("unexpected argument '" + args->positional[0] + "'", kExitUsage);
  Result<server::ServerConfig> config = args->Has("config") ? server::LoadServerConfig(*args->Get("config"))
                                                            : Result<server::ServerConfig>(server::DefaultServerConfig());
  if (!config) return Fail(config.message(), kExitFailure);
  if (const auto list = args->Get("ingress")) config->ingress = SplitCommas(*list);
  if (const auto list = args->Get("subscribers")) config->subscribers = SplitCommas(*list);
  Result<std::optional<double>> duration = args->GetNumber("duration");
  if (!duration) return Fail(duration.message(), kExitUsage);

  server::ServeOptions options;
  options.config_path = args->Get("config").value_or("");
  options.display = args->Has("display") || (!args->Has("no-display") && isatty(STDERR_FILENO));
  options.summary = !args->Has("quiet");
  options.duration_seconds = duration->value_or(0);
  options.busy_poll = args->Has("busy-poll");
  const bool quiet = args->Has("quiet");
  std::string rigs;
  for (const auto& [name, skeleton] : config->characters) rigs += (rigs.empty() ? "" : ", ") + name + " (" + std::to_string(skeleton->size()) + " joints)";
  const std::string source = config->source;

  Result<std::unique_ptr<server::Server>> server = server::Server::Start(std::move(*config), options);
  if (!server) return Fail(server.message(), kExitFailure);
  if (!quiet) {
    std::string ingress, subscribers;
    for (const auto& e : (*server)->ingress()) ingress += (ingress.empty() ? "" : ", ") + e.ToString();
    for (const auto& e : (*server)->subscribers()) subscribers += (subscribers.empty() ? "" : ", ") + e.ToString();
    std::printf("animera serve: configuration %s\n  ingress %s\n  subscribers %s\n  rigs %s\n  kernel %s (%u lanes)\n", source.c_str(),
                ingress.c_str(), subscribers.c_str(), rigs.c_str(), std::string(IsaName(BestIsa())).c_str(), LaneWidth(BestIsa()));
    std::fflush(stdout);
  }
  return (*server)->Run();
}

}  // namespace animera::cli
