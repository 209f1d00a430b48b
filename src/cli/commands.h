// SPDX-License-Identifier: MIT
//
// The animera subcommands. Each takes its arguments after the command name and returns an exit code
// (cli/args.h).
#pragma once

#include <string>
#include <vector>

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
int RunView(const std::vector<std::string>& args);

// Prints "animera: error: MESSAGE" to stderr and returns `code`.
int Fail(const std::string& message, int code);

}  // namespace animera::cli
