// SPDX-License-Identifier: MIT
#include "cli/args.h"
#include "cli/commands.h"

namespace animera::cli {

int RunReplay(const std::vector<std::string>&) { return Fail("replay: not built yet", kExitFailure); }

}  // namespace animera::cli
