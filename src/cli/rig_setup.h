// SPDX-License-Identifier: MIT
//
// The options every command that builds a rig shares (--map, --preset, --no-align, --source-axes,
// --target-axes, --root-scale, --isa), turned into a joint map and a rig.
#pragma once

#include <string>
#include <vector>

#include "base/result.h"
#include "cli/args.h"
#include "rig/joint_map.h"
#include "rig/rig_builder.h"

namespace animera::cli {

// The option specs, to append to a command's own.
std::vector<OptionSpec> RigOptionSpecs();
// Their help text, one option per line.
std::string RigOptionsHelp();

struct RigSetup {
  JointMap map;
  Rig rig;
};
Result<RigSetup> SetUpRig(const Args& args, const Skeleton& source, const Skeleton& target);

}  // namespace animera::cli
