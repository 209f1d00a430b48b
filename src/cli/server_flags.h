// SPDX-License-Identifier: MIT
//
// The `serve` and `demo` flags the registries give: one per listener kind (`--ingress`, `--subscribers`,
// `--vmc-in`: protocols/registry/listeners.h), each replacing the configuration's addresses of that
// kind, and one per output format that names a flag (`--vmc-out ADDRS` with `--vmc-character NAME` and
// `--vmc-stream NAME`: protocols/registry/output_formats.h), each adding destinations, and
// `--destination "LINE[; LINE]"`, destinations as the configuration file writes them (a multicast group);
// and `--timecode "RATE [drop]"`, the configuration's `timecode` line.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"
#include "cli/args.h"
#include "server/config.h"

namespace animera::cli {

std::vector<OptionSpec> ListenerFlagSpecs();
std::vector<OptionSpec> OutputFlagSpecs();
// Help lines for each, in the commands' two-column layout.
std::string ListenerFlagsHelp();
std::string OutputFlagsHelp();

// Errors name the flag.
Status ApplyListenerFlags(const Args& args, server::ServerConfig& config);
// `stream`: the stream a destination sends when its --FORMAT-stream flag is absent.
Status ApplyOutputFlags(const Args& args, server::ServerConfig& config, std::string_view stream = engine::kEveryStream);
// `--timecode "RATE [drop]"` or `--timecode off`, replacing the configuration's; nothing when absent.
Status ApplyTimecodeFlag(const Args& args, server::ServerConfig& config);

}  // namespace animera::cli
