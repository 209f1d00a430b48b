// SPDX-License-Identifier: MIT
//
// The animera subcommands. Each takes its arguments after the command name and returns an exit code
// (cli/args.h).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "cli/args.h"
#include "protocols/shared_key/shared_key.h"

namespace animera::cli {

int RunRetarget(const std::vector<std::string>& args);
int RunInspect(const std::vector<std::string>& args);
int RunBench(const std::vector<std::string>& args);
int RunServe(const std::vector<std::string>& args);
int RunDemo(const std::vector<std::string>& args);
int RunPlay(const std::vector<std::string>& args);
int RunRecord(const std::vector<std::string>& args);
int RunReplay(const std::vector<std::string>& args);
int RunDump(const std::vector<std::string>& args);
int RunDdsListen(const std::vector<std::string>& args);
int RunView(const std::vector<std::string>& args);
int RunKeygen(const std::vector<std::string>& args);

// `--key FILE`: the shared key it holds, none without the option, an error naming the file.
Result<std::optional<SharedKey>> KeyOption(const Args& args);

// Prints "animera: error: MESSAGE" to stderr and returns `code`.
int Fail(const std::string& message, int code);

}  // namespace animera::cli
