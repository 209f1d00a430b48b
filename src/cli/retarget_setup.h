// SPDX-License-Identifier: MIT
//
// The options every command that builds a retarget shares (--map, --preset, --no-align, --source-axes,
// --target-axes, --root-scale, --isa), turned into a joint map and a retarget.
#pragma once

#include <string>
#include <vector>

#include "base/result.h"
#include "cli/args.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"

namespace animera::cli {

// The option specs, to append to a command's own.
std::vector<OptionSpec> RetargetOptionSpecs();
// Their help text, one option per line.
std::string RetargetOptionsHelp();

struct RetargetSetup {
  JointMap map;
  Retarget retarget;
};
Result<RetargetSetup> SetUpRetarget(const Args& args, const Skeleton& source, const Skeleton& target);

}  // namespace animera::cli
