// SPDX-License-Identifier: MIT
//
// glTF 2.0 (.gltf with its buffers, .glb) and VRM (0.x: extension "VRM"; 1.0: "VRMC_vrm") characters,
// read with Debian's TinyGLTF. docs/formats.md has the rules.
#pragma once

#include <string>
#include <string_view>

#include "base/result.h"
#include "io/formats.h"

namespace animera {

// True for a .glb (binary glTF: "glTF" magic) or a JSON glTF (an object with an "asset").
bool IsGltf(std::string_view bytes);
// `where` is the file's path: a .gltf's buffers are found relative to it.
Result<CharacterFile> ParseGltfCharacter(std::string_view bytes, const std::string& where, const LoadOptions& options);

}  // namespace animera
