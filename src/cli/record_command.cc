// SPDX-License-Identifier: MIT
#include "cli/args.h"
#include "cli/commands.h"

namespace animera::cli {

int RunRecord(const std::vector<std::string>&) { return Fail("record: not built yet", kExitFailure); }

}  // namespace animera::cli
