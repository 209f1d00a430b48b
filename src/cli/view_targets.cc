// SPDX-License-Identifier: MIT
#include "cli/view_targets.h"

#include <filesystem>
#include <memory>

#include "cli/args.h"
#include "io/formats.h"

namespace animera::cli {

Result<ViewSetup> SetUpView(const std::string& targets, const std::string& stream) {
  net::SocketOptions sink_options;
  sink_options.receive_buffer_bytes = 4096;
  Result<net::UdpSocket> sink = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), sink_options);
  if (!sink) return MakeError("view: " + sink.message());
  ViewSetup setup{std::move(*sink), server::DefaultServerConfig(), {}};
  server::ServerConfig& config = setup.config;
  config.listeners = server::ServerConfig::EphemeralListeners();
  for (const std::string& spec : SplitCommas(targets)) {
    std::string name = spec;
    if (config.characters.count(name) == 0) {
      Result<CharacterFile> target = LoadCharacter(name, SkeletonOnly());
      if (!target) return MakeError("--targets: " + target.message());
      const std::string stem = std::filesystem::path(name).stem().string();
      if (!stem.empty() && config.characters.count(stem) == 0) name = stem;
      config.characters[name] = std::make_shared<const Skeleton>(std::move(target->skeleton));
      if (target->format == "gltf") setup.drawn_files.emplace_back(name, spec);
    }
    engine::Destination d;
    d.address = setup.sink.LocalEndpoint();
    d.stream = stream;
    d.character = name;
    config.destinations.push_back(std::move(d));
  }
  return setup;
}

Result<std::unique_ptr<server::Server>> StartViewServer(ViewSetup& setup, double seconds) {
  server::ServeOptions serve;
  serve.pose_board = true;
  serve.display = false;
  serve.summary = false;
  serve.duration_seconds = seconds;
  return server::Server::Start(std::move(setup.config), serve);
}

}  // namespace animera::cli
