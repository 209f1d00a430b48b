// SPDX-License-Identifier: MIT
//
// The server's configuration: a line-oriented text file ('#' comments), documented in docs/server.md:
//
//   listen ingress 127.0.0.1:47800          # where sources send (repeat for more addresses)
//   listen subscribers 127.0.0.1:47801      # where clients subscribe
//   listen vmc 0.0.0.0:39539 [stream NAME] [skeleton FILE]   # VMC performers send here
//                                           # (any row of protocols/registry/listeners.h)
//   character hero chars/hero.skel          # a named character (any character file), relative to this file
//   stream cmu skeleton cmu                 # a stream's source skeleton when the source does not announce
//   destination 127.0.0.1:39539 stream cmu character unity [format vmc] [preset P | map FILE] [no-align]
//   destination 239.1.2.3:9000 stream cmu character unity [ttl N] [interface IF]   # a multicast group
//   destination dds topic poses stream cmu character humanik [qos reliable|best-effort] [history N] [domain D]
//   key animera.key                         # a shared key: every native datagram tagged (protocols/shared_key/shared_key.h)
//   stream_timeout_ms 1000                  # and the other settings below
//
// `rig` is accepted for `character` (its older name). With no file, the embedded defaults apply: both
// loopback addresses on the default ports of the listeners that are on by default, and the built-in
// characters (humanik, ipi, cmu, unity). A file starts from those defaults; its `listen` lines replace
// the default addresses of their kind.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"
#include "engine/engine_config.h"
#include "protocols/registry/listeners.h"
#include "protocols/shared_key/shared_key.h"
#include "rig/skeleton.h"

namespace animera::server {

// One socket to listen on: a row of the listener registry (protocols/registry/listeners.h), an address,
// and what its decoder is made with.
struct Listener {
  const ListenerKind* kind = nullptr;
  std::string address;  // HOST[:PORT]; the kind's default port when none is given
  ListenerSettings settings;
};

// How the shell sends to a multicast destination's group: at most `ttl` router hops (1: the local link),
// out of `interface` (empty: the one the route to the group names).
struct MulticastGroup {
  net::Endpoint address;  // its port is ignored
  uint8_t ttl = 1;
  std::string interface;
};

// A destination of a format with a transport of its own (`destination dds ...`): the sink the shell
// opens for it (OutputFormat::open_sink) and hands the frames sent to `address`.
struct DestinationSink {
  net::Endpoint address;  // its destination's, engine::SinkAddress(n)
  const OutputFormat* format = nullptr;
  SinkSetup setup;

  friend bool operator==(const DestinationSink&, const DestinationSink&) = default;
};

// What the engine is configured with, plus where the server listens and how its loop runs.
struct ServerConfig : engine::EngineConfig {
  std::string source = "embedded defaults";  // the file it came from, for messages
  // Every socket, in the order given; with none of a kind that is on by default, that kind listens on
  // loopback (127.0.0.1 and ::1) at its default port.
  std::vector<Listener> listeners = DefaultListeners();
  // Set: datagrams of keyed listeners and formats carry its tag, and those in without a good one are dropped.
  std::optional<SharedKey> key = std::nullopt;
  // With a key: a keyed datagram sent more than this from the server's wall clock is refused
  // (protocols/shared_key/replay_guard.h); keyed hosts' clocks must agree within it.
  uint32_t key_freshness_ms = 10'000;
  // The multicast destinations given a `ttl` or an `interface`; the first line for a group decides.
  std::vector<MulticastGroup> groups;
  uint32_t receive_batch = 64;        // datagrams per recvmmsg
  uint32_t stats_interval_ms = 1000;  // the live stats line
  std::vector<DestinationSink> sinks;  // one per destination whose format has a sink, in line order
  // The file each `character` line loaded, by the character's name, with the registry entry that read
  // it (io/formats.h: "gltf" for glTF, GLB and VRM): the files the web viewer may serve its page.
  struct CharacterSource {
    std::string path;  // as resolved from the configuration's directory
    std::string format;
  };
  std::map<std::string, CharacterSource> character_files;

  // Replaces the listeners of `kind` (a registry row's name) with `addresses`.
  Status Listen(std::string_view kind, const std::vector<std::string>& addresses, const ListenerSettings& settings = {});
  // The addresses listed for `kind`.
  std::vector<std::string> AddressesOf(std::string_view kind) const;

  static std::vector<Listener> DefaultListeners();
  // The kinds that are on by default, each on 127.0.0.1 at any free port: for servers that commands and
  // tests embed.
  static std::vector<Listener> EphemeralListeners();
};

// The embedded defaults, with the built-in characters.
ServerConfig DefaultServerConfig();

// `timecode RATE [drop]` or `timecode off` without the word `timecode`: the rate, or none. Messages say
// what is wrong; the caller names the line or the flag.
Result<std::optional<timing::TimecodeRate>> ParseTimecodeSetting(std::span<const std::string_view> words);

// Errors name the file, the line and what is wrong; relative paths are taken from the file's directory.
Result<ServerConfig> ParseServerConfig(std::string_view text, const std::string& path);
Result<ServerConfig> LoadServerConfig(const std::string& path);
// `lines`: destination lines without the word `destination`, separated by ';' (`serve --destination`),
// added to `config` as its file's would be; errors name `where` and the line.
Status AddDestinations(ServerConfig& config, std::string_view lines, const std::string& where);

}  // namespace animera::server
