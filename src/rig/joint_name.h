// SPDX-License-Identifier: MIT
//
// A joint name reduced to the spelling naming families compare: namespaces, rig prefixes and side
// markers taken off, the side spelled out in front.
#pragma once

#include <string>
#include <string_view>

namespace animera {

// Lower case, alphanumerics only, with namespaces ("mixamorig:", "Character1_") and common rig prefixes
// removed, and side markers spelled out: "mixamorig:LeftArm", "left_arm" and "Left Arm" all give
// "leftarm"; "upperarm_l" gives "leftupperarm"... (see joint_name.cc and docs/joint-maps.md for the
// exact rules).
std::string NormalizeJointName(std::string_view name);

}  // namespace animera
