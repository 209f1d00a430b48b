// SPDX-License-Identifier: MIT
#include "io/scene.h"

namespace animera {

bool IsFbx(std::string_view bytes) { return bytes.substr(0, 18) == "Kaydara FBX Binary"; }

Result<CharacterFile> ParseSceneCharacter(std::string_view, const std::string& where, const LoadOptions&) {
  return MakeError(where + ": FBX is not read yet");
}

}  // namespace animera
