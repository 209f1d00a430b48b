// SPDX-License-Identifier: MIT
//
// The files beside a glTF that its buffers and images name, which a page reading it fetches next: the
// only files the viewer serves beyond the ones it is given (viewer/http_files.h).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"

namespace animera::viewer {

// Each `uri` of the glTF JSON's buffers[] and images[] that is a relative reference to a file (not a
// data: URI), percent-decoded as glTF 2.0 says (RFC 3986), in order and each once, "." segments
// dropped: the path, relative to the glTF's directory, a browser asks for. A URI that is absolute (a
// scheme such as "file:" or "C:", or a leading '/'), has a ".." or empty segment (after decoding, so
// "%2e%2e" too), holds a backslash or a NUL, or has a malformed escape, is left out: it is not a file
// beside the glTF. The error says why the JSON cannot be read.
Result<std::vector<std::string>> GltfFileReferences(std::string_view gltf_json);

}  // namespace animera::viewer
