// SPDX-License-Identifier: MIT
#include "cli/args.h"
#include "cli/commands.h"

namespace animera::cli {

int RunDump(const std::vector<std::string>&) { return Fail("dump: not built yet", kExitFailure); }

}  // namespace animera::cli
