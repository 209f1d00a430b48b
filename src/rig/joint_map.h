// SPDX-License-Identifier: MIT
//
// Which source joint drives each target joint. A map comes from a file, a preset or automatic matching;
// the rig builder then checks it against both hierarchies.
//
// Map file: one `target = source` per line, '#' comments, blank lines ignored. A target joint listed
// with `-` as its source is explicitly left unmapped.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"
#include "rig/role.h"
#include "rig/skeleton.h"

namespace animera {

struct JointMap {
  std::vector<int> source_of_target;  // per target joint: the source joint index, or -1 for unmapped
  std::string description;            // how the map was made, e.g. "preset cmu:biovision", "file walk.map"
  // Pairs a preset or the automatic map left out to follow both hierarchies, one line each saying why.
  std::vector<std::string> left_out = {};  // (initialised so that {map, description} stays complete)
};

// Errors name the file, the line and the joint (unknown target or source joint, duplicate target).
Result<JointMap> ParseJointMap(std::string_view text, const std::string& where, const Skeleton& source,
                               const Skeleton& target);
Result<JointMap> LoadJointMap(const std::string& path, const Skeleton& source, const Skeleton& target);

// `preset` is "SOURCE:TARGET" family ids (e.g. "cmu:humanik"); either side may be "auto" or omitted
// ("cmu:" or ":unreal" or "cmu") to detect that side's family. Joints are matched by role; pairs that
// break either hierarchy are left out (rig/hierarchy_fit.h) and listed in `left_out`.
Result<JointMap> PresetJointMap(std::string_view preset, const Skeleton& source, const Skeleton& target);

// Detects both families and matches by role; target joints left over are matched to the source joint
// with the same normalised name; then the fewest pairs that break either hierarchy are left out, so the
// rig builder accepts the map. Never fails; the description and coverage tell how well it did.
JointMap AutoJointMap(const Skeleton& source, const Skeleton& target);

// The roles AutoJointMap matches a skeleton's joints by: the file's own (VRM's humanoid map), else its
// detected family's, with legs no family names found by their words (rig/leg_roles.h).
std::vector<Role> AutoRoles(const Skeleton& skeleton);

// Formats as a map file that ParseJointMap reads back.
std::string FormatJointMap(const JointMap& map, const Skeleton& source, const Skeleton& target);

}  // namespace animera
