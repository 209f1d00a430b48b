// SPDX-License-Identifier: MIT
//
// Fits a joint map to both hierarchies, the rule the retarget builder holds every map to (docs/math.md):
// a mapped target joint's nearest mapped ancestor must read an ancestor of its own source joint (or the
// same joint). Automatic maps and presets pair joints by name and role alone, so on rigs whose limbs hang
// from control bones (an arm below a "torso_ctrl" beside the spine) they break it; this leaves out the
// fewest pairs that mend it, and says which and why.
#pragma once

#include <string>
#include <vector>

#include "rig/skeleton.h"

namespace animera {

// A pair left out, and why: the pair it conflicts with, named.
struct LeftOutPair {
  size_t target = 0;
  int source = -1;
  std::string line;  // "'Spine2' <- 'spine_2' left out: 'spine_2' is not above 'upper_arm_l', which ..."
};

// Unmaps the smallest set of target joints after which `source_of_target` (per target joint: a source
// joint index, or -1) follows both hierarchies; on a tie it keeps the joint nearer the target root. Rigs too
// large for the exact search (millions of joint and mapped-ancestor pairs) are fitted root first instead,
// which may leave out more. Returns the pairs left out in target order; none when the map already followed
// both.
std::vector<LeftOutPair> FitToHierarchies(const Skeleton& source, const Skeleton& target,
                                          std::vector<int>& source_of_target);

}  // namespace animera
