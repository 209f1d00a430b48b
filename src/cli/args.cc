// SPDX-License-Identifier: MIT
#include "cli/args.h"

#include <algorithm>

#include "base/text_reader.h"

namespace animera::cli {

std::optional<std::string> Args::Get(const std::string& name) const {
  auto it = values.find(name);
  if (it == values.end()) return std::nullopt;
  return it->second;
}

Result<std::optional<double>> Args::GetNumber(const std::string& name) const {
  const std::optional<std::string> text = Get(name);
  if (!text) return std::optional<double>();
  double value = 0;
  if (!ParseDouble(*text, value)) return MakeError("--" + name + " expects a number, not '" + *text + "'");
  return std::optional<double>(value);
}

Result<Args> ParseArgs(const std::vector<std::string>& arguments, const std::vector<OptionSpec>& spec) {
  Args args;
  for (size_t i = 0; i < arguments.size(); ++i) {
    const std::string& a = arguments[i];
    if (a.size() < 3 || a.compare(0, 2, "--") != 0) {
      if (a.size() > 1 && a[0] == '-' && a != "-") return MakeError("unknown option '" + a + "'");
      args.positional.push_back(a);
      continue;
    }
    std::string name = a.substr(2), value;
    bool has_value = false;
    if (const size_t eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_value = true;
    }
    const OptionSpec* found = nullptr;
    for (const OptionSpec& s : spec) {
      if (s.name == name) found = &s;
    }
    if (found == nullptr) return MakeError("unknown option '--" + name + "'");
    if (!found->takes_value) {
      if (has_value) return MakeError("option '--" + name + "' takes no value");
      args.flags.insert(name);
      continue;
    }
    if (!has_value) {
      if (i + 1 >= arguments.size()) return MakeError("option '--" + name + "' needs a value");
      value = arguments[++i];
    }
    if (args.values.count(name)) return MakeError("option '--" + name + "' is given twice");
    args.values[name] = value;
  }
  return args;
}

std::vector<std::string> SplitCommas(const std::string& text) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t end = std::min(text.find(',', start), text.size());
    if (end > start) out.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return out;
}

}  // namespace animera::cli
