// SPDX-License-Identifier: MIT
#include "rig/hierarchy_fit.h"

#include <algorithm>

namespace animera {
namespace {

// Beyond this many (joint, kept ancestor) states the exact search would cost too much memory; such rigs
// (thousands of joints in one chain) are fitted greedily instead, root first.
constexpr size_t kMaxStates = size_t{1} << 22;

// The mapped ancestors of each target joint, root first: the joints that may be its nearest kept one.
std::vector<std::vector<int>> MappedAncestors(const Skeleton& target, const std::vector<int>& m, size_t& states) {
  std::vector<std::vector<int>> ancestors(target.size());
  states = 0;
  for (size_t j = 0; j < target.size(); ++j) {
    const int p = target[j].parent;
    if (p != kNoParent) {
      ancestors[j] = ancestors[p];
      if (m[p] >= 0) ancestors[j].push_back(p);
    }
    states += ancestors[j].size() + 1;
    if (states > kMaxStates) return {};
  }
  return ancestors;
}

// Keeps the most mapped joints. best[j][s] is the most joints keepable in j's subtree when its nearest kept
// ancestor is ancestors[j][s - 1] (s == 0: none). Joints are listed parents first, so children are solved
// before their parents by walking the list backwards.
std::vector<bool> KeepMost(const Skeleton& source, const Skeleton& target, const std::vector<int>& m,
                           const std::vector<std::vector<int>>& ancestors) {
  const size_t nt = target.size();
  std::vector<std::vector<int>> children(nt);
  for (size_t j = 0; j < nt; ++j) {
    if (target[j].parent != kNoParent) children[target[j].parent].push_back(static_cast<int>(j));
  }
  const auto fits = [&](size_t j, size_t s) {
    return m[j] >= 0 && (s == 0 || source.IsAncestorOrSelf(m[ancestors[j][s - 1]], m[j]));
  };
  std::vector<std::vector<int>> best(nt);
  std::vector<int> kept_below(nt, 0);  // per j: its children's best when j itself is kept
  for (size_t j = nt; j-- > 0;) {
    const size_t states = ancestors[j].size() + 1;
    best[j].assign(states, 0);
    int below_if_kept = 0;
    for (const int c : children[j]) below_if_kept += best[c].back();  // j is then c's nearest kept ancestor
    for (size_t s = 0; s < states; ++s) {
      int skipped = 0;
      for (const int c : children[j]) skipped += best[c][s];
      best[j][s] = fits(j, s) ? std::max(skipped, 1 + below_if_kept) : skipped;
    }
    kept_below[j] = below_if_kept;
  }
  // Down again, choosing as the counts say; a tie keeps the joint (the one nearer the root).
  std::vector<bool> keep(nt, false);
  std::vector<size_t> state(nt, 0);
  for (size_t j = 0; j < nt; ++j) {
    const int p = target[j].parent;
    if (p != kNoParent) state[j] = keep[p] ? ancestors[j].size() : state[p];
    keep[j] = fits(j, state[j]) && 1 + kept_below[j] >= best[j][state[j]];
  }
  return keep;
}

// Root first, each joint that breaks the rule with the joints kept so far is left out.
std::vector<bool> KeepGreedily(const Skeleton& source, const Skeleton& target, const std::vector<int>& m) {
  std::vector<bool> keep(target.size(), false);
  std::vector<int> nearest_kept(target.size(), -1);
  for (size_t j = 0; j < target.size(); ++j) {
    const int p = target[j].parent;
    const int a = p == kNoParent ? -1 : (keep[p] ? p : nearest_kept[p]);
    nearest_kept[j] = a;
    keep[j] = m[j] >= 0 && (a < 0 || source.IsAncestorOrSelf(m[a], m[j]));
  }
  return keep;
}

std::string Pair(const Skeleton& source, const Skeleton& target, size_t t, int s) {
  return "'" + target[t].name + "' <- '" + source[s].name + "'";
}

// Why joint j, mapped to m[j] but left out, could not stay: its nearest kept ancestor reads a joint that is
// not above m[j], or m[j] is not above the joint a kept descendant reads (one of the two holds, or keeping
// j as well would have kept more).
std::string Reason(const Skeleton& source, const Skeleton& target, const std::vector<int>& m,
                   const std::vector<bool>& keep, size_t j) {
  const std::string left_out = Pair(source, target, j, m[j]) + " left out: ";
  int a = target[j].parent;
  while (a != kNoParent && !keep[a]) a = target[a].parent;
  if (a != kNoParent && !source.IsAncestorOrSelf(m[a], m[j])) {
    return left_out + "its ancestor " + Pair(source, target, static_cast<size_t>(a), m[a]) + " reads a joint that is not above '" +
           source[m[j]].name + "' in the source";
  }
  for (size_t d = j + 1; d < target.size(); ++d) {
    if (!keep[d] || !target.IsAncestorOrSelf(static_cast<int>(j), static_cast<int>(d))) continue;
    int between = target[d].parent;
    while (between != static_cast<int>(j) && !keep[between]) between = target[between].parent;
    if (between == static_cast<int>(j) && !source.IsAncestorOrSelf(m[j], m[d])) {
      return left_out + "'" + source[m[j]].name + "' is not above '" + source[m[d]].name + "', which its descendant " +
             Pair(source, target, d, m[d]) + " reads";
    }
  }
  return left_out + "it conflicts with the pairs kept around it";
}

}  // namespace

std::vector<LeftOutPair> FitToHierarchies(const Skeleton& source, const Skeleton& target,
                                          std::vector<int>& source_of_target) {
  std::vector<int>& m = source_of_target;
  const std::vector<bool> already = KeepGreedily(source, target, m);
  bool follows = true;
  for (size_t j = 0; j < target.size(); ++j) follows = follows && (m[j] < 0 || already[j]);
  if (follows) return {};

  size_t states = 0;
  const std::vector<std::vector<int>> ancestors = MappedAncestors(target, m, states);
  const std::vector<bool> keep = ancestors.empty() ? already : KeepMost(source, target, m, ancestors);
  std::vector<LeftOutPair> left_out;
  for (size_t j = 0; j < target.size(); ++j) {
    if (m[j] >= 0 && !keep[j]) left_out.push_back({j, m[j], Reason(source, target, m, keep, j)});
  }
  for (size_t j = 0; j < target.size(); ++j) {
    if (!keep[j]) m[j] = -1;
  }
  return left_out;
}

}  // namespace animera
