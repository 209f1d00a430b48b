// SPDX-License-Identifier: MIT
#include <cstdio>

#include "cli/args.h"
#include "cli/commands.h"
#include "protocols/shared_key/shared_key.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera keygen FILE\n"
    "\n"
    "Writes a new random shared key to FILE (readable by its owner only; an existing file is never\n"
    "overwritten). Give the same file to the server (`key FILE` in its configuration, or serve --key)\n"
    "and to every client (--key FILE on play, record and replay): every native-protocol datagram then\n"
    "carries a 40-byte tag of the key, and the server drops any without a good one (`unauthenticated`),\n"
    "and any it has seen before or that is not fresh (`replayed`, `untimely`). See docs/server.md, Security.\n";

}  // namespace

Result<std::optional<SharedKey>> KeyOption(const Args& args) {
  const std::optional<std::string> path = args.Get("key");
  if (!path) return std::optional<SharedKey>();
  Result<SharedKey> key = SharedKey::Load(*path);
  if (!key) return MakeError("--key: " + key.message());
  return std::optional<SharedKey>(*key);
}

int RunKeygen(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"help", false}});
  if (!args) return Fail(args.message() + " (see animera keygen --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  if (args->positional.size() != 1) return Fail("keygen needs one FILE (see animera keygen --help)", kExitUsage);
  if (Status made = SharedKey::Create(args->positional[0]); !made) return Fail(made.message(), kExitFailure);
  std::printf("keygen: wrote a new shared key to %s\n", args->positional[0].c_str());
  return kExitOk;
}

}  // namespace animera::cli
