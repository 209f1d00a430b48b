// SPDX-License-Identifier: MIT
#include "random_rig.h"

#include <string>

namespace animera::test {
namespace {

double Uniform(std::mt19937& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
bool Chance(std::mt19937& rng, double p) { return Uniform(rng, 0.0, 1.0) < p; }
Vec3 RandomOffset(std::mt19937& rng) {
  return Vec3(static_cast<float>(Uniform(rng, -10, 10)), static_cast<float>(Uniform(rng, -10, 10)),
              static_cast<float>(Uniform(rng, -10, 10)));
}

}  // namespace

glm::dquat RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return glm::normalize(glm::dquat(n(rng), n(rng), n(rng), n(rng)));
}

std::vector<Quat> RandomPose(std::mt19937& rng, size_t joints) {
  std::vector<Quat> pose;
  for (size_t i = 0; i < joints; ++i) pose.push_back(FromGlm(RandomRotation(rng)));
  return pose;
}

Skeleton RandomSkeleton(std::mt19937& rng, size_t joints, bool random_axes, const std::string& prefix) {
  SkeletonBuilder builder(prefix + "skeleton");
  for (size_t i = 0; i < joints; ++i) {
    Joint j;
    j.name = prefix + std::to_string(i);
    // Mostly chains, sometimes branches: humanoid-like trees.
    j.parent = i == 0 ? kNoParent
                      : (Chance(rng, 0.7) ? static_cast<int>(i) - 1
                                          : std::uniform_int_distribution<int>(0, static_cast<int>(i) - 1)(rng));
    j.offset = RandomOffset(rng);
    j.rest_rotation = random_axes ? FromGlm(RandomRotation(rng)) : kIdentityQuat;
    builder.Add(std::move(j));
  }
  return std::move(builder.Build("random").value());
}

RandomRig MakeRandomRig(std::mt19937& rng, const RandomRigOptions& options) {
  const size_t ns = std::uniform_int_distribution<size_t>(options.min_joints, options.max_joints)(rng);
  RandomRig rig;
  rig.source = RandomSkeleton(rng, ns, options.random_source_axes, "s");

  // Target joints in source order; each source joint's counterpart (or, when skipped, the counterpart of
  // its nearest kept ancestor) is where its children attach.
  SkeletonBuilder builder("target");
  std::vector<int> map;
  auto add = [&](int parent, int source_joint) {
    Joint j;
    j.name = "t" + std::to_string(map.size());
    j.parent = parent;
    j.offset = RandomOffset(rng);
    j.rest_rotation = options.random_target_axes ? FromGlm(RandomRotation(rng)) : kIdentityQuat;
    builder.Add(std::move(j));
    map.push_back(source_joint);
    return static_cast<int>(map.size()) - 1;
  };
  const int extra_root = Chance(rng, options.extra_root) ? add(kNoParent, -1) : kNoParent;
  std::vector<int> attach(ns, kNoParent);
  for (size_t i = 0; i < ns; ++i) {
    const int sp = rig.source[i].parent;
    int parent = sp == kNoParent ? extra_root : attach[sp];
    const bool keep = i == 0 ? extra_root == kNoParent || !Chance(rng, options.skip_source)
                             : !Chance(rng, options.skip_source);
    if (!keep) {
      attach[i] = parent;  // never kNoParent: the source root is only skipped below an extra root
      continue;
    }
    if (parent != kNoParent && Chance(rng, options.extra_target)) parent = add(parent, -1);
    const int mapped = Chance(rng, options.unmapped_target) ? -1 : static_cast<int>(i);
    attach[i] = add(parent, mapped);
    if (mapped >= 0 && Chance(rng, options.shared_source)) attach[i] = add(attach[i], mapped);
  }
  rig.target = std::move(builder.Build("random target").value());
  rig.map.source_of_target = map;
  if (!options.unread_source_length) {
    std::vector<bool> read(ns, false);
    for (const int s : map) {
      if (s >= 0) read[static_cast<size_t>(s)] = true;
    }
    SkeletonBuilder zeroed(rig.source.name());
    for (size_t i = 0; i < ns; ++i) {
      Joint joint = rig.source[i];
      if (!read[i]) joint.offset = Vec3(0.0f);
      zeroed.Add(std::move(joint));
    }
    rig.source = std::move(zeroed.Build("random source").value());
  }
  rig.map.description = "random";
  return rig;
}

}  // namespace animera::test
