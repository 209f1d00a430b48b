// SPDX-License-Identifier: MIT
//
// `view`'s targets: each a character of the server `view` runs and a destination of one stream (or
// every stream) sent to a socket nobody reads, so the server computes its frames as for any receiver
// and the viewer shows them.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "base/result.h"
#include "net/endpoint.h"
#include "server/config.h"

namespace animera::cli {

// Adds each of the comma-separated `targets` (built-in names or character files) to `config`. A file is
// named as a configuration would name it, by its stem (avatar.gltf: "avatar"), unless a built-in or an
// earlier target has that name. Returns the (name, file) pairs the page can draw as meshes (glTF, GLB,
// VRM: three.js's GLTFLoader reads them); an error names the target that did not load.
Result<std::vector<std::pair<std::string, std::string>>> AddViewTargets(server::ServerConfig& config, const std::string& targets,
                                                                       const net::Endpoint& sink, const std::string& stream);

}  // namespace animera::cli
