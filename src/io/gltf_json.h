// SPDX-License-Identifier: MIT
//
// The JSON of a written glTF file (nlohmann-json): the base file's own JSON kept member for member, or a
// new one for a skeleton alone, with what the writer added to the model put in.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include <tiny_gltf.h>

#include "base/result.h"

namespace animera::gltf {

// How many buffer views, accessors and animations the base file has; the model's entries after them
// were added by the writer and are appended to the JSON.
struct BaseCounts {
  size_t views = 0;
  size_t accessors = 0;
  size_t animations = 0;
};

// The JSON text of the file to write. `base_json` is the base file's JSON; without one, the JSON of a
// new file holding the skeleton model (its asset, scene, nodes and skin) is made. Into it go the
// model's buffers (buffer 0 the binary chunk when `binary`, every other buffer a data: URI), images
// moved into buffer 0, animated nodes rewritten from a matrix to TRS, and the appended buffer views,
// accessors and animations. Compact when `binary`, else indented by two spaces. Errors name `where`:
// JSON that does not parse, nests deeper than 512, or whose arrays are not the ones TinyGLTF read.
Result<std::string> GltfJson(const tinygltf::Model& model, std::optional<std::string_view> base_json,
                             const BaseCounts& base, bool binary, const std::string& where);

}  // namespace animera::gltf
