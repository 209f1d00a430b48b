// SPDX-License-Identifier: MIT
#include "cli/args.h"
#include "cli/commands.h"

namespace animera::cli {

int RunDemo(const std::vector<std::string>&) { return Fail("demo: not built yet", kExitFailure); }

}  // namespace animera::cli
