// SPDX-License-Identifier: MIT
#include "io/gltf.h"

namespace animera {

bool IsGltf(std::string_view bytes) { return bytes.substr(0, 4) == "glTF"; }

Result<CharacterFile> ParseGltfCharacter(std::string_view, const std::string& where, const LoadOptions&) {
  return MakeError(where + ": glTF is not read yet");
}

}  // namespace animera
