// SPDX-License-Identifier: MIT
#include "protocols/vmc/humanoid.h"

#include <unordered_map>

namespace animera::vmc {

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
