// SPDX-License-Identifier: MIT
#include "protocols/vmc/humanoid.h"

#include <cstdio>
#include <cstdlib>
#include <unordered_map>

#include "io/formats.h"

namespace animera::vmc {

const Skeleton& Humanoid() {
  static const Skeleton humanoid = [] {
    Result<CharacterFile> file = LoadCharacter("unity", SkeletonOnly());
    if (!file) {  // the built-in file is tested; this is a broken build, not a user error
      std::fprintf(stderr, "animera: built-in character 'unity': %s\n", file.message().c_str());
      std::abort();
    }
    return std::move(file->skeleton);
  }();
  return humanoid;
}

int HumanoidBone(std::string_view name) {
  static const std::unordered_map<std::string_view, int> bones = [] {
    std::unordered_map<std::string_view, int> map;
    const Skeleton& h = Humanoid();
    for (size_t j = 0; j < h.size(); ++j) map.emplace(h[j].name, static_cast<int>(j));
    return map;
  }();
  const auto it = bones.find(name);
  return it == bones.end() ? -1 : it->second;
}

}  // namespace animera::vmc
