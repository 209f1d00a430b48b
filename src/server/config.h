// SPDX-License-Identifier: MIT
//
// The server's configuration: a line-oriented text file ('#' comments), documented in docs/server.md:
//
//   listen ingress 127.0.0.1:47800          # where sources send (repeat for more addresses)
//   listen subscribers 127.0.0.1:47801      # where clients subscribe
//   rig humanik rigs/humanik.skel           # a named skeleton (.skel or .bvh), relative to this file
//   stream cmu skeleton cmu                 # a stream's source skeleton when the source does not announce
//   destination 127.0.0.1:9000 stream cmu rig humanik [preset cmu:humanik | map FILE] [no-align]
//   stream_timeout_ms 1000                  # and the other settings below
//
// With no file, the embedded defaults apply: both loopback addresses on the default ports, and the
// built-in rigs (humanik, ipi, cmu). A file starts from those defaults; its `listen` lines replace the
// default addresses.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "base/result.h"
#include "rig/skeleton.h"

namespace animera::server {

struct Destination {
  std::string address;  // host:port
  std::string stream;
  std::string rig;
  std::string preset;
  std::string joint_map;  // map file contents
  bool align_rest_pose = true;
};

struct ServerConfig {
  std::string source = "embedded defaults";  // the file it came from, for messages
  std::vector<std::string> ingress{"127.0.0.1:47800", "[::1]:47800"};
  std::vector<std::string> subscribers{"127.0.0.1:47801", "[::1]:47801"};
  std::map<std::string, std::shared_ptr<const Skeleton>> rigs;  // name -> skeleton
  std::map<std::string, std::string> stream_skeletons;          // stream -> rig name
  std::vector<Destination> destinations;

  uint32_t stream_timeout_ms = 1000;         // a stream with no frame for this long is reported stale
  uint32_t heartbeat_interval_ms = 1000;     // told to subscribers
  uint32_t subscription_expiry_ms = 5000;    // a subscription without a heartbeat for this long ends
  uint32_t max_subscriptions = 1024;
  uint32_t max_subscriptions_per_address = 64;
  uint32_t subscribe_requests_per_second = 100;  // per address; more are dropped as a flood
  uint32_t receive_batch = 64;               // datagrams per recvmmsg
  uint32_t stats_interval_ms = 1000;         // the live stats line
  // Off (the default): of several frames of one stream in one receive batch only the newest is
  // retargeted, so a server that fell behind catches up at once. On: every frame is retargeted and sent
  // (for recording every pose; under overload the backlog then grows instead).
  bool publish_every_frame = false;
};

// The embedded defaults, with the built-in rigs.
ServerConfig DefaultServerConfig();

// Errors name the file, the line and what is wrong; relative paths are taken from the file's directory.
Result<ServerConfig> ParseServerConfig(std::string_view text, const std::string& path);
Result<ServerConfig> LoadServerConfig(const std::string& path);

}  // namespace animera::server
