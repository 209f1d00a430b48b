// SPDX-License-Identifier: MIT
//
// Joint naming families of common skeletons, each a table from a humanoid role to the joint name that
// family uses. They drive presets and automatic joint maps.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "rig/joint_name.h"
#include "rig/role.h"
#include "rig/skeleton.h"

namespace animera {

// One row of a family's table. A role has one primary row; alias rows (listed after it) give other
// names the family uses for the same role, e.g. iPi's "Hip" and "Hips".
struct FamilyJoint {
  Role role;
  std::string_view joint;  // the family's joint name for this role (matched after NormalizeJointName)
  bool alias = false;      // true for an alternative name of a role whose primary row comes earlier
};

struct NameFamily {
  std::string_view id;           // preset name: "cmu", "ipi", "humanik", "unity", "vrm1", "unreal"...
  std::string_view description;  // e.g. "Maya HumanIK / Mixamo"
  std::span<const FamilyJoint> joints;
};

// In table order: cmu, biovision, ipi, humanik, unity, vrm1, unreal, then the mocap systems' own
// (rig/system_skeletons.h). FindFamily returns nullptr for an unknown id.
std::span<const NameFamily> NameFamilies();
const NameFamily* FindFamily(std::string_view id);

// Fewer joints than this matching a family's names is taken as "not that family".
inline constexpr size_t kMinFamilyMatch = 3;

// The family whose names match most of the skeleton's joints (on a tie, the one with fewer roles the
// skeleton lacks, then the earlier in table order; nullptr when none matches at least kMinFamilyMatch),
// and how many joints matched: the joints
// AssignRoles gives a role. `matched` is the best count even when `family` is nullptr.
struct FamilyMatch {
  const NameFamily* family = nullptr;
  size_t matched = 0;
};
FamilyMatch DetectFamily(const Skeleton& skeleton);

// For each joint of `skeleton`, its role in `family` (Role::kCount when it has none). Names are
// compared after NormalizeJointName. Each role goes to at most one joint: the one matching the earliest
// table row (primary before alias), and among joints with the same normalised name the first in
// skeleton order (nearest the root).
std::vector<Role> AssignRoles(const Skeleton& skeleton, const NameFamily& family);

// The role a family gives this name (compared after NormalizeJointName, primary and alias rows), or
// Role::kCount. For files that name their bones by a family's names, e.g. VRM's humanoid map:
// RoleOfName(*FindFamily("unity"), "leftUpperLeg") is Role::kLeftUpperLeg.
Role RoleOfName(const NameFamily& family, std::string_view name);

}  // namespace animera
