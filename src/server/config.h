// SPDX-License-Identifier: MIT
//
// The server's configuration: a line-oriented text file ('#' comments), documented in docs/server.md:
//
//   listen ingress 127.0.0.1:47800          # where sources send (repeat for more addresses)
//   listen subscribers 127.0.0.1:47801      # where clients subscribe
//   listen vmc 0.0.0.0:39539 [stream NAME] [skeleton FILE]   # VMC performers send here
//   character hero chars/hero.skel          # a named character (any character file), relative to this file
//   stream cmu skeleton cmu                 # a stream's source skeleton when the source does not announce
//   destination 127.0.0.1:39539 stream cmu character unity [format vmc] [preset P | map FILE] [no-align]
//   key animera.key                         # a shared key: every native datagram tagged (protocols/shared_key/shared_key.h)
//   stream_timeout_ms 1000                  # and the other settings below
//
// `rig` is accepted for `character` (its older name). With no file, the embedded defaults apply: both
// loopback addresses on the default ports, and the built-in characters (humanik, ipi, cmu, unity). A file
// starts from those defaults; its `listen` lines replace the default addresses of their kind.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "base/result.h"
#include "engine/engine_config.h"
#include "protocols/shared_key/shared_key.h"
#include "rig/skeleton.h"

namespace animera::server {

// A socket VMC performers send to. Each sender (address and port) is a stream: named `stream`, or
// "vmc:ADDRESS:PORT" after the sender when no name is given.
struct VmcListener {
  std::string address;  // host:port
  std::string stream;
  // The model whose own bone rotations the sender sends; null: VRM's normalised humanoid (identity
  // rests, offsets from the sender's bone positions).
  std::shared_ptr<const Skeleton> skeleton;
};

// What the engine is configured with, plus where the server listens and how its loop runs.
struct ServerConfig : engine::EngineConfig {
  std::string source = "embedded defaults";  // the file it came from, for messages
  std::vector<std::string> ingress{"127.0.0.1:47800", "[::1]:47800"};
  std::vector<std::string> subscribers{"127.0.0.1:47801", "[::1]:47801"};
  std::vector<VmcListener> vmc;
  // Set: native datagrams in and out carry its tag, and those in without a good one are dropped.
  std::optional<SharedKey> key = std::nullopt;
  uint32_t receive_batch = 64;        // datagrams per recvmmsg
  uint32_t stats_interval_ms = 1000;  // the live stats line
};

inline constexpr uint16_t kDefaultVmcPort = 39539;  // a VMC marionette's (receiver's) port

// The embedded defaults, with the built-in characters.
ServerConfig DefaultServerConfig();

// Errors name the file, the line and what is wrong; relative paths are taken from the file's directory.
Result<ServerConfig> ParseServerConfig(std::string_view text, const std::string& path);
Result<ServerConfig> LoadServerConfig(const std::string& path);

// `HOST[:PORT]` with kDefaultVmcPort when the port is left out ("[::1]" for IPv6).
Result<net::Endpoint> ParseVmcAddress(std::string_view text);

}  // namespace animera::server
