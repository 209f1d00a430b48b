// SPDX-License-Identifier: MIT
#include "synthetic_rig.h"

#include <string>

namespace animera::bench {
namespace {

Quat RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return FromGlm(glm::normalize(glm::dquat(n(rng), n(rng), n(rng), n(rng))));
}

Skeleton MakeSkeleton(std::mt19937& rng, const std::vector<int>& parents, const std::string& prefix, bool axes) {
  SkeletonBuilder builder(prefix);
  std::uniform_real_distribution<float> u(-10, 10);
  for (size_t i = 0; i < parents.size(); ++i) {
    Joint j;
    j.name = prefix + std::to_string(i);
    j.parent = parents[i];
    j.offset = Vec3(u(rng), u(rng), u(rng));
    j.rest_rotation = axes ? RandomRotation(rng) : kIdentityQuat;
    builder.Add(std::move(j));
  }
  return std::move(builder.Build().value());
}

}  // namespace

SyntheticPair MakeSyntheticPair(size_t joints, uint32_t seed, bool source_axes) {
  std::mt19937 rng(seed);
  SyntheticPair pair;
  pair.parents.resize(joints);
  for (size_t i = 0; i < joints; ++i) {
    pair.parents[i] = i == 0 ? kNoParent : (rng() % 4 != 0 ? static_cast<int>(i) - 1 : static_cast<int>(rng() % i));
  }
  pair.source = MakeSkeleton(rng, pair.parents, "joint", source_axes);
  pair.target = MakeSkeleton(rng, pair.parents, "joint", true);
  return pair;
}

Skeleton MakeSyntheticTarget(const std::vector<int>& parents, uint32_t seed) {
  std::mt19937 rng(seed);
  return MakeSkeleton(rng, parents, "joint", true);
}

}  // namespace animera::bench
