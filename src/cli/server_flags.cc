// SPDX-License-Identifier: MIT
#include "cli/server_flags.h"

#include <algorithm>
#include <cstdio>

#include "protocols/registry/listeners.h"
#include "protocols/registry/output_formats.h"

namespace animera::cli {
namespace {

std::string Option(std::string_view format, std::string_view what) { return std::string(format) + "-" + std::string(what); }

// "  --flag VALUE         text\n", the text wrapped under its column.
std::string HelpLine(const std::string& option, const std::string& text) {
  constexpr size_t kColumn = 23, kWidth = 104;
  std::string out = "  " + option;
  out += out.size() + 1 < kColumn ? std::string(kColumn - out.size(), ' ') : " ";
  size_t width = out.size();
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find(' ', start);
    if (end == std::string::npos) end = text.size();
    const std::string word = text.substr(start, end - start);
    if (width + word.size() + 1 > kWidth && width > kColumn) {
      out += "\n" + std::string(kColumn, ' ');
      width = kColumn;
    } else if (width > kColumn) {
      out += " ", ++width;
    }
    out += word;
    width += word.size();
    start = end + 1;
  }
  return out + "\n";
}

}  // namespace

std::vector<OptionSpec> ListenerFlagSpecs() {
  std::vector<OptionSpec> specs;
  for (const ListenerKind& kind : ListenerKinds()) specs.push_back({std::string(kind.flag)});
  return specs;
}

std::vector<OptionSpec> OutputFlagSpecs() {
  std::vector<OptionSpec> specs;
  for (const OutputFormat& format : OutputFormats()) {
    if (format.flag.empty()) continue;
    specs.push_back({std::string(format.flag)});
    specs.push_back({Option(format.name, "character")});
    specs.push_back({Option(format.name, "stream")});
  }
  specs.push_back({"destination"});
  return specs;
}

std::string ListenerFlagsHelp() {
  std::string help;
  for (const ListenerKind& kind : ListenerKinds()) {
    help += HelpLine("--" + std::string(kind.flag) + " ADDRS", "listen for " + std::string(kind.description) +
                                                                     " on these comma-separated HOST[:PORT] (port " +
                                                                     std::to_string(kind.default_port) + " by default), instead of the "
                                                                     "configuration's `listen " + std::string(kind.name) + "` addresses");
  }
  return help;
}

std::string OutputFlagsHelp() {
  std::string help;
  for (const OutputFormat& format : OutputFormats()) {
    if (format.flag.empty()) continue;
    const std::string name(format.name);
    help += HelpLine("--" + std::string(format.flag) + " ADDRS", "send every frame as " + std::string(format.description) +
                                                                       " to these comma-separated HOST[:PORT] (port " +
                                                                       std::to_string(format.default_port) + " by default)");
    help += HelpLine("--" + Option(name, "character") + " NAME", "the character sent so (default: " + std::string(format.character) + ")");
    help += HelpLine("--" + Option(name, "stream") + " NAME", "the stream sent so (default: every stream)");
  }
  help += HelpLine("--destination \"LINE\"", "add destinations as the configuration's `destination` lines give them "
                                            "(docs/server.md), several separated by ';': e.g. \"239.1.2.3:9000 stream S "
                                            "character C ttl 4 interface eth1\", a multicast group");
  return help;
}

Status ApplyListenerFlags(const Args& args, server::ServerConfig& config) {
  for (const ListenerKind& kind : ListenerKinds()) {
    const auto list = args.Get(std::string(kind.flag));
    if (!list) continue;
    if (Status s = config.Listen(kind.name, SplitCommas(*list)); !s) return MakeError("--" + std::string(kind.flag) + ": " + s.message());
  }
  return Ok{};
}

Status ApplyOutputFlags(const Args& args, server::ServerConfig& config, std::string_view stream) {
  if (const auto lines = args.Get("destination")) {
    if (Status s = server::AddDestinations(config, *lines, "--destination"); !s) return s;
  }
  for (const OutputFormat& format : OutputFormats()) {
    if (format.flag.empty()) continue;
    const std::string flag(format.flag), character_flag = Option(format.name, "character"), stream_flag = Option(format.name, "stream");
    const auto addresses = args.Get(flag);
    if ((args.Has(character_flag) || args.Has(stream_flag)) && !addresses) {
      return MakeError("--" + character_flag + " and --" + stream_flag + " go with --" + flag);
    }
    if (!addresses) continue;
    const std::string character = args.Get(character_flag).value_or(std::string(format.character));
    if (!config.characters.count(character)) return MakeError("--" + character_flag + ": no character named '" + character + "'");
    for (const std::string& text : SplitCommas(*addresses)) {
      Result<net::Endpoint> address = net::Endpoint::Parse(text, format.default_port);
      if (!address) return MakeError("--" + flag + ": " + address.message());
      engine::Destination d;
      d.address = *address;
      d.stream = args.Get(stream_flag).value_or(std::string(stream));
      d.character = character;
      d.format = &format;
      config.destinations.push_back(std::move(d));
    }
  }
  return Ok{};
}

Status ApplyTimecodeFlag(const Args& args, server::ServerConfig& config) {
  const auto text = args.Get("timecode");
  if (!text) return Ok{};
  std::vector<std::string_view> words;
  for (size_t start = 0; start < text->size();) {
    const size_t end = std::min(text->find(' ', start), text->size());
    if (end > start) words.push_back(std::string_view(*text).substr(start, end - start));
    start = end + 1;
  }
  Result<std::optional<timing::TimecodeRate>> rate = server::ParseTimecodeSetting(words);
  if (!rate) return MakeError("--timecode: " + rate.message());
  config.timecode = *rate;
  return Ok{};
}

}  // namespace animera::cli
