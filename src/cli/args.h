// SPDX-License-Identifier: MIT
//
// Command-line parsing for the animera subcommands: `--name value`, `--name=value`, `--flag`, and
// positional arguments. Each command declares what it accepts, so anything else is an error that
// names the offending argument.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "base/result.h"

namespace animera::cli {

struct OptionSpec {
  std::string name;  // without the leading dashes
  bool takes_value = true;
};

struct Args {
  std::map<std::string, std::string> values;
  std::set<std::string> flags;
  std::vector<std::string> positional;

  bool Has(const std::string& name) const { return values.count(name) || flags.count(name); }
  std::optional<std::string> Get(const std::string& name) const;
  // The option's value parsed as a number; an error naming the option when it is not one.
  Result<std::optional<double>> GetNumber(const std::string& name) const;
};

Result<Args> ParseArgs(const std::vector<std::string>& arguments, const std::vector<OptionSpec>& spec);

// "a,b,,c" -> {"a", "b", "c"}: a comma-separated option value, empty items dropped.
std::vector<std::string> SplitCommas(const std::string& text);

// Exit codes shared by every command (documented in README.md).
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // the command ran and failed: bad file, bad map...
inline constexpr int kExitUsage = 2;    // the command line itself is wrong

}  // namespace animera::cli
