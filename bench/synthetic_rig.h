// SPDX-License-Identifier: MIT
//
// Skeleton pairs for benchmarks: one random tree (mostly chains, like a humanoid with fingers), given
// twice with different random joint axes and bone lengths, and the same joint names, so a map by index
// or by name is valid and every target joint reads one source joint. Deterministic for a seed.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "rig/skeleton.h"

namespace animera::bench {

struct SyntheticPair {
  std::vector<int> parents;
  Skeleton source, target;
};

// `source_axes` false gives the source identity rest rotations, as a BVH capture has.
SyntheticPair MakeSyntheticPair(size_t joints, uint32_t seed, bool source_axes = true);
// Another target for the same tree and names, with its own random joint axes and bone lengths.
Skeleton MakeSyntheticTarget(const std::vector<int>& parents, uint32_t seed);

}  // namespace animera::bench
