// SPDX-License-Identifier: MIT
//
// `view`'s server: each target a character of it and a destination of one stream (or every stream)
// sent to a socket nobody reads, so the server computes its frames as for any receiver and the viewer
// shows them.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "base/result.h"
#include "net/udp_socket.h"
#include "server/config.h"
#include "server/server.h"

namespace animera::cli {

// What `view` serves before its server starts: the socket nobody reads that its destinations send to
// (it must outlive the server), the server's configuration on loopback ports with one destination per
// target (each of the comma-separated `targets`, built-in names or character files, on `stream`), and
// the (name, file) pairs the page can draw as meshes (glTF, GLB, VRM: three.js's GLTFLoader reads
// them). A file is named as a configuration would name it, by its stem (avatar.gltf: "avatar"), unless
// a built-in or an earlier target has that name. An error names the target that did not load.
struct ViewSetup {
  net::UdpSocket sink;
  server::ServerConfig config;
  std::vector<std::pair<std::string, std::string>> drawn_files;
};
Result<ViewSetup> SetUpView(const std::string& targets, const std::string& stream);

// The server on `setup`'s configuration (taken from it): poses for the viewer, no stats line and no
// summary, stopping after `seconds` (0: at SIGINT).
Result<std::unique_ptr<server::Server>> StartViewServer(ViewSetup& setup, double seconds);

}  // namespace animera::cli
