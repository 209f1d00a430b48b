// SPDX-License-Identifier: MIT
//
// FBX characters (and the other scene formats assimp reads), read with Debian's assimp: the armature's
// bones as a skeleton, takes as clips. docs/formats.md has the rules.
#pragma once

#include <string>
#include <string_view>

#include "base/result.h"
#include "io/formats.h"

namespace animera {

// True for a binary FBX ("Kaydara FBX Binary") or an ASCII one ("; FBX" header).
bool IsFbx(std::string_view bytes);
Result<CharacterFile> ParseSceneCharacter(std::string_view bytes, const std::string& where, const LoadOptions& options);

}  // namespace animera
