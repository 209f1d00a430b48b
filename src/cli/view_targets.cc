// SPDX-License-Identifier: MIT
#include "cli/view_targets.h"

#include <filesystem>
#include <memory>

#include "cli/args.h"
#include "io/formats.h"

namespace animera::cli {

Result<std::vector<std::pair<std::string, std::string>>> AddViewTargets(server::ServerConfig& config, const std::string& targets,
                                                                       const net::Endpoint& sink, const std::string& stream) {
  std::vector<std::pair<std::string, std::string>> drawn;
  for (const std::string& spec : SplitCommas(targets)) {
    std::string name = spec;
    if (config.characters.count(name) == 0) {
      Result<CharacterFile> target = LoadCharacter(name, SkeletonOnly());
      if (!target) return MakeError("--targets: " + target.message());
      const std::string stem = std::filesystem::path(name).stem().string();
      if (!stem.empty() && config.characters.count(stem) == 0) name = stem;
      config.characters[name] = std::make_shared<const Skeleton>(std::move(target->skeleton));
      if (target->format == "gltf") drawn.emplace_back(name, spec);
    }
    engine::Destination d;
    d.address = sink;
    d.stream = stream;
    d.character = name;
    config.destinations.push_back(std::move(d));
  }
  return drawn;
}

}  // namespace animera::cli
