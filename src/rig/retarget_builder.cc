// SPDX-License-Identifier: MIT
#include "rig/retarget_builder.h"
#include "math/swing.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/matrix.hpp>

namespace animera {
namespace {

constexpr uint32_t kSignBit = 0x80000000u;

// The handedness mirror used when the axis conversion flips handedness: negate x. For a rotation
// quaternion, conjugating by a mirror F maps the vector part v to det(F) F v, here (x, y, z) -> (x, -y, -z).
constexpr glm::dvec3 kMirrorScale{-1.0, 1.0, 1.0};
glm::dquat MirrorRotation(const glm::dquat& q) { return glm::dquat(q.w, q.x, -q.y, -q.z); }

// A character's rest pose along its up axis: its lowest and highest joint or end site, and the height of
// the joint that takes root motion above the lowest.
struct Standing {
  double height = 0;  // highest minus lowest
  double hips = 0;    // the root-motion joint above the lowest
};
Standing MeasureStanding(const std::vector<glm::dvec3>& positions, const Skeleton& skeleton,
                         const std::vector<glm::dquat>& world_rotation, int hips, glm::dvec3 up) {
  double lowest = std::numeric_limits<double>::max(), highest = std::numeric_limits<double>::lowest();
  for (size_t i = 0; i < skeleton.size(); ++i) {
    const double h = glm::dot(positions[i], up);
    lowest = std::min(lowest, h);
    highest = std::max(highest, h);
    if (skeleton[i].end_site) {
      const double e = glm::dot(positions[i] + world_rotation[i] * glm::dvec3(*skeleton[i].end_site), up);
      lowest = std::min(lowest, e);
      highest = std::max(highest, e);
    }
  }
  return Standing{highest - lowest, glm::dot(positions[hips], up) - lowest};
}

// How far the given joints spread from one of them, summed.
double Spread(const std::vector<glm::dvec3>& positions, const std::vector<int>& joints, int from) {
  double sum = 0;
  for (const int j : joints) sum += glm::length(positions[j] - positions[from]);
  return sum;
}

// A topmost mapped joint lower than this share of its character's height is no hip (a foot, or hips with
// no legs below them): its height above the lowest point says nothing of the character's size.
constexpr double kMinHipShare = 0.25;

// The ratio of the two characters' sizes: of their hip heights when both topmost mapped joints stand as
// hips do, else of how far the mapped joints spread from the topmost one (the same pairs on both sides);
// `fallback` (the unit ratio) when a measure is zero.
double SizeRatio(const Standing& source, const Standing& target, double source_spread, double target_spread,
                 double fallback) {
  const bool hips = source.hips >= kMinHipShare * source.height && target.hips >= kMinHipShare * target.height;
  const double s = hips ? source.hips : source_spread, t = hips ? target.hips : target_spread;
  return s > 1e-9 && t > 1e-9 ? t / s : fallback;
}

// The lowest joint of `s` that is an ancestor of (or is) every one of `joints`; -1 for none.
int CommonAncestor(const Skeleton& s, const std::vector<int>& joints) {
  int common = joints.empty() ? -1 : joints.front();
  for (const int joint : joints) {
    while (common != kNoParent && !s.IsAncestorOrSelf(common, joint)) common = s[common].parent;
    if (common == kNoParent) return -1;
  }
  return common;
}

// The joint the source bone from `top` down to `bottom` hangs from: when exactly one joint on the path
// gives the bone its length (the others have no offset, like CMU's LeftFingerBase on LeftHand), that
// joint's parent, whose frame the whole bone is rigid in; otherwise `top`.
int RigidBoneRoot(const Skeleton& source, int top, int bottom) {
  double length = 0;
  for (int p = bottom; p != top; p = source[p].parent) length += glm::length(glm::dvec3(source[p].offset));
  int root = top, segments = 0;
  for (int p = bottom; p != top; p = source[p].parent) {
    if (glm::length(glm::dvec3(source[p].offset)) > 1e-6 * length) root = source[p].parent, ++segments;
  }
  return segments == 1 ? root : top;
}

// The source joint each mapped target joint turns with: its own, except that a bone whose source is rigid
// in the frame of a skipped joint below it (RigidBoneRoot; docs/math.md, "Rest-pose alignment") turns with
// the chain down to that joint, so it follows the source bone in every frame. Not when a joint mapped below
// reads a source joint off that chain; a second target joint on the same source joint turns with the first.
std::vector<int> SourceJointsTurnedWith(const Skeleton& source, const Skeleton& target, const std::vector<int>& m,
                                        const std::vector<int>& mapped_ancestor, const std::vector<int>& bone_end) {
  std::vector<int> reads(m);
  for (size_t j = 0; j < target.size(); ++j) {
    const int a = mapped_ancestor[j];
    if (m[j] >= 0 && a >= 0 && m[a] == m[j]) reads[j] = reads[a];
    if (bone_end[j] < 0 || reads[j] != m[j]) continue;
    const int root = RigidBoneRoot(source, m[j], m[bone_end[j]]);
    bool below = true;
    for (size_t d = j + 1; d < target.size() && below; ++d) {
      if (m[d] >= 0 && m[d] != m[j] && target.IsAncestorOrSelf(static_cast<int>(j), static_cast<int>(d))) {
        below = source.IsAncestorOrSelf(root, m[d]);
      }
    }
    if (below) reads[j] = root;
  }
  return reads;
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s.empty() ? "(none)" : s;
}

}  // namespace

std::string Coverage::Summary() const {
  char line[256];
  std::snprintf(line, sizeof line,
                "mapped %zu/%zu target joints, %zu unmapped, %zu of %zu source joints unused, %zu chains",
                mapped.size(), target_joints, unmapped_targets.size(), unused_sources.size(), source_joints,
                chains.size());
  return line;
}

std::string Coverage::Format() const {
  std::string s = "map: " + map_description + "\n" + Summary() + "\n";
  for (const auto& [target, source] : mapped) s += "  " + target + " <- " + source + "\n";
  for (const auto& [target, chain] : chains) {
    std::string c;
    for (const std::string& n : chain) c += (c.empty() ? "" : " * ") + n;
    s += "  chain: " + target + " <- " + c + "\n";
  }
  for (const std::string& line : left_out) s += "  " + line + "\n";
  s += "unmapped target joints (keep their rest rotation): " + JoinNames(unmapped_targets) + "\n";
  s += "unused source joints: " + JoinNames(unused_sources) + "\n";
  return s;
}

Result<Retarget> BuildRetarget(const Skeleton& source, const Skeleton& target, const JointMap& map,
                     const RetargetOptions& options) {
  const size_t ns = source.size(), nt = target.size();
  const std::vector<int>& m = map.source_of_target;
  if (m.size() != nt) {
    return MakeError("joint map has " + std::to_string(m.size()) + " entries but target skeleton '" + target.name() +
                     "' has " + std::to_string(nt) + " joints");
  }
  for (size_t j = 0; j < nt; ++j) {
    if (m[j] < -1 || m[j] >= static_cast<int>(ns)) {
      return MakeError("target joint '" + target[j].name + "': map names source joint #" + std::to_string(m[j]) +
                       " but the source has " + std::to_string(ns) + " joints");
    }
  }
  const Isa isa = options.isa.value_or(BestIsa());
  if (!IsaSupported(isa)) return MakeError("rig: ISA " + std::string(IsaName(isa)) + " is not supported here");

  // Axis conversion: M = scale * Rc (* F when handedness flips). The mirror F is applied to source data as
  // a sign step; only the proper rotation Rc is folded into A and C.
  const AxisConvention source_axes = options.source_axes.value_or(source.axes());
  const AxisConvention target_axes = options.target_axes.value_or(target.axes());
  const glm::dmat3 conversion = ConversionMatrix(source_axes, target_axes);
  const double unit_scale = target_axes.units_per_meter / source_axes.units_per_meter;
  glm::dmat3 rotation_part = conversion / unit_scale;
  const bool mirror = glm::determinant(rotation_part) < 0;
  if (mirror) {
    rotation_part = rotation_part * glm::dmat3(glm::dvec3(kMirrorScale.x, 0, 0), glm::dvec3(0, kMirrorScale.y, 0),
                                               glm::dvec3(0, 0, kMirrorScale.z));
  }
  const glm::dquat rc = glm::normalize(glm::quat_cast(rotation_part));

  // Source rest pose, mirrored when needed, then expressed in target coordinates: S_i = Rc * G0_i.
  std::vector<glm::dquat> source_local(ns);
  for (size_t i = 0; i < ns; ++i) {
    const glm::dquat q = ToGlmD(source[i].rest_rotation);
    source_local[i] = mirror ? MirrorRotation(q) : q;
  }
  std::vector<glm::dquat> s_world(ns);
  std::vector<glm::dvec3> s_position(ns);  // target coordinates, source units
  {
    std::vector<glm::dquat> g(ns);
    std::vector<glm::dvec3> p(ns);
    for (size_t i = 0; i < ns; ++i) {
      const glm::dvec3 offset = glm::dvec3(source[i].offset) * (mirror ? kMirrorScale : glm::dvec3(1.0));
      const int parent = source[i].parent;
      g[i] = parent == kNoParent ? source_local[i] : g[parent] * source_local[i];
      p[i] = parent == kNoParent ? offset : p[parent] + g[parent] * offset;
      s_world[i] = rc * g[i];
      s_position[i] = rc * p[i];
    }
  }
  auto source_world = [&](int i) { return i < 0 ? rc : s_world[i]; };

  // Nearest mapped ancestor of each target joint, and the source chain each mapped joint reads.
  std::vector<int> mapped_ancestor(nt, -1);
  for (size_t j = 0; j < nt; ++j) {
    for (int a = target[j].parent; a != kNoParent; a = target[a].parent) {
      if (m[a] >= 0) {
        mapped_ancestor[j] = a;
        break;
      }
    }
  }
  for (size_t j = 0; j < nt; ++j) {
    if (m[j] < 0) continue;
    const int a = mapped_ancestor[j];
    const int ma = a < 0 ? -1 : m[a];
    if (ma >= 0 && !source.IsAncestorOrSelf(ma, m[j])) {
      return MakeError("target joint '" + target[j].name + "' maps to source joint '" + source[m[j]].name +
                       "', but its mapped ancestor '" + target[a].name + "' maps to '" + source[ma].name +
                       "', which is not an ancestor of '" + source[m[j]].name +
                       "' in the source; the map must follow both hierarchies");
    }
  }
  // Each mapped joint's bone: the one mapped joint below it on another source joint, when there is one.
  std::vector<int> bone_end(nt, -1);
  for (size_t j = 0; j < nt; ++j) {
    int next = -1, count = 0;
    for (size_t c = j + 1; m[j] >= 0 && c < nt; ++c) {
      if (m[c] >= 0 && mapped_ancestor[c] == static_cast<int>(j) && m[c] != m[j]) next = static_cast<int>(c), ++count;
    }
    if (count == 1) bone_end[j] = next;
  }
  const std::vector<int> reads = SourceJointsTurnedWith(source, target, m, mapped_ancestor, bone_end);
  std::vector<std::vector<uint32_t>> chain(nt);  // source joints, root side first
  std::vector<bool> source_used(ns, false);
  for (size_t j = 0; j < nt; ++j) {
    if (m[j] < 0) continue;
    const int ma = mapped_ancestor[j] < 0 ? -1 : reads[mapped_ancestor[j]];
    for (int s = reads[j]; s != ma; s = source[s].parent) chain[j].push_back(static_cast<uint32_t>(s));
    std::reverse(chain[j].begin(), chain[j].end());
    for (uint32_t s : chain[j]) source_used[s] = true;
  }

  // Target rest pose, aligned to the source's when asked: a mapped joint with exactly one mapped bone
  // below it is swung so that bone points where the source's does. Relative geometry below a joint
  // does not change, so the bone vector in the joint's own frame comes from the unaligned rest pose.
  const RestPose target_rest = ComputeRestPose(target);
  std::vector<glm::dquat> rest_local(nt), rest_world(nt);
  for (size_t j = 0; j < nt; ++j) {
    const int p = target[j].parent;
    rest_local[j] = ToGlmD(target[j].rest_rotation);
    rest_world[j] = p == kNoParent ? rest_local[j] : rest_world[p] * rest_local[j];
    const int next = bone_end[j];
    if (!options.align_rest_pose || next < 0) continue;
    const glm::dvec3 bone_local = glm::conjugate(target_rest.world_rotation[j]) *
                                  (target_rest.world_position[next] - target_rest.world_position[j]);
    const glm::dvec3 bone_world = rest_world[j] * bone_local;
    const glm::dvec3 source_bone = s_position[m[next]] - s_position[m[j]];
    if (glm::length(bone_world) < 1e-9 || glm::length(source_bone) < 1e-9) continue;
    rest_world[j] = SwingBetween(bone_world, source_bone) * rest_world[j];
    rest_local[j] = p == kNoParent ? rest_world[j] : glm::conjugate(rest_world[p]) * rest_world[j];
  }
  auto parent_world = [&](size_t j) {
    return target[j].parent == kNoParent ? glm::dquat(1, 0, 0, 0) : rest_world[target[j].parent];
  };

  Retarget rig;
  rig.conversion = conversion;
  rig.target_rest_local.resize(nt);
  for (size_t j = 0; j < nt; ++j) rig.target_rest_local[j] = FromGlm(glm::normalize(rest_local[j]));

  // Per joint A and C, then the table layout.
  std::vector<JointPlan> plans(nt);
  for (size_t j = 0; j < nt; ++j) {
    if (m[j] < 0) {
      // Unmapped: keeps its (aligned) rest local rotation; its children still come out right because
      // their A uses this joint's rest world rotation.
      plans[j].a = FromGlm(glm::normalize(rest_local[j]));
      continue;
    }
    const int ma = mapped_ancestor[j] < 0 ? -1 : reads[mapped_ancestor[j]];
    plans[j].a = FromGlm(glm::normalize(glm::conjugate(parent_world(j)) * source_world(ma)));
    plans[j].c = FromGlm(glm::normalize(glm::conjugate(source_world(reads[j])) * rest_world[j]));
    plans[j].sources = chain[j];
  }
  // The mirror's vector part picks up det(F) = -1: components the mirror keeps change sign.
  const uint32_t mirror_sign[3] = {kMirrorScale.x < 0 ? 0 : kSignBit, kMirrorScale.y < 0 ? 0 : kSignBit,
                                   kMirrorScale.z < 0 ? 0 : kSignBit};
  rig.table = PackRetargetTable(isa, static_cast<uint32_t>(ns), plans, mirror ? mirror_sign : nullptr);
  RetargetTable& table = rig.table;

  // Root motion: the lowest target joint above every mapped one (its ancestors are all unmapped and stay
  // at rest) takes the source hips' world position, scaled, in its parent's rest frame. Normally that is
  // the topmost mapped joint, the hips; when mapped joints hang beside each other from an unmapped one
  // (a pelvis and a spine under a body control) it is that joint, so the legs move with the body.
  std::vector<int> mapped_targets, mapped_sources;
  for (size_t k = 0; k < nt; ++k) {
    if (m[k] >= 0) mapped_targets.push_back(static_cast<int>(k)), mapped_sources.push_back(m[k]);
  }
  const int hips_target = CommonAncestor(target, mapped_targets);
  const int hips_source = hips_target < 0 ? -1 : m[hips_target] >= 0 ? m[hips_target] : CommonAncestor(source, mapped_sources);
  rig.root_scale = unit_scale;
  if (hips_source >= 0) {
    rig.root_source = hips_source;
    if (options.root_scale) {
      rig.root_scale = *options.root_scale;
    } else {
      const RestPose source_rest = ComputeRestPose(source);
      const RestPose aligned = ComputeRestPose(target, rest_local);
      const Standing hs = MeasureStanding(source_rest.world_position, source, source_rest.world_rotation, hips_source,
                                          AxisVector(source_axes.up));
      const Standing ht = MeasureStanding(aligned.world_position, target, aligned.world_rotation, hips_target,
                                          AxisVector(target_axes.up));
      rig.root_scale = SizeRatio(hs, ht, Spread(source_rest.world_position, mapped_sources, hips_source),
                                 Spread(aligned.world_position, mapped_targets, hips_target), rig.root_scale);
    }
    if (!(rig.root_scale > 0) || rig.root_scale > kMaxRootScale) {
      return MakeError("root scale " + std::to_string(rig.root_scale) + (options.root_scale ? "" : " (the ratio of the characters' sizes)") +
                       " is out of range: it must be above 0 and at most " + std::to_string(static_cast<int>(kMaxRootScale)));
    }
    RootMotion& root = table.root;
    root.target_joint = hips_target;
    root.mirror_scale = mirror ? Vec3(kMirrorScale) : Vec3(1.0f);
    std::vector<int> path;
    for (int s = source[hips_source].parent; s != kNoParent; s = source[s].parent) path.push_back(s);
    std::reverse(path.begin(), path.end());
    for (size_t i = 0; i < path.size(); ++i) {
      const int next = i + 1 < path.size() ? path[i + 1] : hips_source;
      const glm::dvec3 offset = glm::dvec3(source[next].offset) * (mirror ? kMirrorScale : glm::dvec3(1.0));
      root.path.push_back({static_cast<uint32_t>(path[i]), Vec3(offset)});
      source_used[path[i]] = true;
    }
    const RestPose aligned = ComputeRestPose(target, rest_local);
    const int p = target[hips_target].parent;
    const glm::dquat parent_rotation = p == kNoParent ? glm::dquat(1, 0, 0, 0) : aligned.world_rotation[p];
    const glm::dvec3 parent_position = p == kNoParent ? glm::dvec3(0.0) : aligned.world_position[p];
    const glm::dmat3 to_parent = glm::mat3_cast(glm::conjugate(parent_rotation));
    root.linear = glm::mat3(rig.root_scale * to_parent * glm::mat3_cast(rc));
    root.constant = Vec3(-(to_parent * parent_position));
  }

  Coverage& coverage = rig.coverage;
  coverage.map_description = map.description.empty() ? "given" : map.description;
  coverage.left_out = map.left_out;
  coverage.source_joints = ns;
  coverage.target_joints = nt;
  for (size_t j = 0; j < nt; ++j) {
    if (m[j] < 0) {
      coverage.unmapped_targets.push_back(target[j].name);
      continue;
    }
    coverage.mapped.emplace_back(target[j].name, source[m[j]].name);
    if (chain[j].size() >= 2) {
      std::vector<std::string> names;
      for (uint32_t s : chain[j]) names.push_back(source[s].name);
      coverage.chains.emplace_back(target[j].name, std::move(names));
    }
  }
  for (size_t i = 0; i < ns; ++i) {
    if (!source_used[i]) coverage.unused_sources.push_back(source[i].name);
  }
  return rig;
}

Result<JointMap> ChooseJointMap(const Skeleton& source, const Skeleton& target, const RetargetOptions& options,
                                const std::string& where) {
  if (!options.joint_map.empty() && !options.preset.empty()) return MakeError(where + ": give a joint map or a preset, not both");
  if (!options.joint_map.empty()) return ParseJointMap(options.joint_map, where, source, target);
  if (!options.preset.empty()) return PresetJointMap(options.preset, source, target);
  return AutoJointMap(source, target);
}

Result<Retarget> BuildRetarget(const Skeleton& source, const Skeleton& target, const RetargetOptions& options,
                               const std::string& where) {
  Result<JointMap> map = ChooseJointMap(source, target, options, where);
  if (!map) return map.error();
  return BuildRetarget(source, target, *map, options);
}

}  // namespace animera
