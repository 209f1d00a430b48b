// SPDX-License-Identifier: MIT
//
// Builds the immutable rig table for a source skeleton, a target skeleton and a joint map, once, off
// the frame path. docs/math.md derives what it computes; the errors name the joints concerned.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "base/result.h"
#include "kernel/isa.h"
#include "math/axes.h"
#include "rig/joint_map.h"
#include "kernel/retarget_table.h"
#include "rig/skeleton.h"

namespace animera {

// The largest root scale a retarget takes: a thousand (metres onto a character in millimetres). Larger
// ones only come from degenerate skeletons or typing errors, and would carry root positions out of float.
inline constexpr double kMaxRootScale = 1000.0;
// The longest a foot may take to plant or let go with contacts on, in seconds.
inline constexpr double kMaxContactBlendSeconds = 10.0;

// How a retarget is built: which joint reads which, and the builder's settings. One value type for every
// place that asks for a retarget (the command line, a subscription, a configured destination, the
// engine's outputs): two equal values build the same table.
struct RetargetOptions {
  // The joint map: a map file's text (`target = source` lines, rig/joint_map.h), or a preset of naming
  // families (`cmu:humanik`); neither: automatic. Not both (ChooseJointMap refuses it).
  std::string joint_map;
  std::string preset;
  // Swing each mapped target bone onto the source's rest bone direction first, so a difference of rest
  // poses (A-pose vs T-pose, splayed legs) does not leak into the result.
  bool align_rest_pose = true;
  // Factor for root translation; by default the ratio of the characters' sizes: their rest hip heights,
  // or, when the joint taking root motion stands low (hips with no legs), how far the mapped joints spread from it, falling
  // back to the unit ratio when a size is zero (docs/math.md, "Root translation"). At most kMaxRootScale,
  // given or computed.
  std::optional<double> root_scale;
  // Axis conventions; by default each skeleton's own.
  std::optional<AxisConvention> source_axes;
  std::optional<AxisConvention> target_axes;
  // Backend the table is laid out for; by default BestIsa().
  std::optional<Isa> isa;
  // Contact-aware retargeting after the kernel (src/contacts/, docs/contacts.md): planted feet, legs
  // solved by two-bone IK, root translation scaled by the legs' length ratio. Off: the kernel's output
  // as it is. The blend is how long a planted foot takes to settle to its height and to let go, in
  // seconds (across the floor it plants at once).
  bool contacts = false;
  double contact_blend_seconds = 0.1;

  friend bool operator==(const RetargetOptions&, const RetargetOptions&) = default;
};

// What a map covers, for people: reported by every build.
struct Coverage {
  std::string map_description;
  size_t source_joints = 0;
  size_t target_joints = 0;
  std::vector<std::pair<std::string, std::string>> mapped;  // (target, source), target order
  std::vector<std::string> unmapped_targets;                // keep their rest local rotation
  std::vector<std::string> unused_sources;                  // read by no target joint
  std::vector<std::string> left_out;  // pairs the map left out to follow both hierarchies, and why (JointMap)
  // Target joints that read several source joints composed: (target, source chain root first).
  std::vector<std::pair<std::string, std::vector<std::string>>> chains;

  // A multi-line report: counts, then mapped pairs, chains, pairs left out, unmapped and unused joints.
  std::string Format() const;
  // One line: "mapped 21/21 target joints, 0 unmapped, 10 of 31 source joints unused, 2 chains".
  std::string Summary() const;
};

struct Retarget {
  RetargetTable table;
  Coverage coverage;
  // The target local rotations the rig produces for the source's rest pose: the target's rest pose,
  // aligned to the source's when alignment is on.
  std::vector<Quat> target_rest_local;
  double root_scale = 1.0;
  int root_source = -1;  // the source joint whose world position the root motion follows (the hips)
  glm::dmat3 conversion{1.0};  // source coordinates -> target coordinates (see ConversionMatrix)
};

// Builds with `map`; the map fields of `options` are not read.
Result<Retarget> BuildRetarget(const Skeleton& source, const Skeleton& target, const JointMap& map,
                     const RetargetOptions& options = {});

// The joint map `options` asks for; `where` names the map text in errors (its file, or who sent it).
Result<JointMap> ChooseJointMap(const Skeleton& source, const Skeleton& target, const RetargetOptions& options,
                                const std::string& where);
// ChooseJointMap, then BuildRetarget.
Result<Retarget> BuildRetarget(const Skeleton& source, const Skeleton& target, const RetargetOptions& options,
                               const std::string& where);

}  // namespace animera
