// SPDX-License-Identifier: MIT
#include "cli/args.h"
#include "cli/commands.h"

namespace animera::cli {

int RunPlay(const std::vector<std::string>&) { return Fail("play: not built yet", kExitFailure); }

}  // namespace animera::cli
