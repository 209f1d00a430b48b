// SPDX-License-Identifier: MIT
//
// glTF 2.0 (.gltf with its buffers, .glb) and VRM (0.x: extension "VRM"; 1.0: "VRMC_vrm") characters,
// read with Debian's TinyGLTF. docs/formats.md ("glTF 2.0 and VRM") has the rules. In short: the
// skeleton is one skin's joints (LoadOptions::skin picks among several), parents first, in the bind
// pose of its inverse bind matrices, in glTF's axes (Y up, +Z forward, right-handed, metres; VRM 0.x
// faces -Z); a VRM's humanoid map gives the joints their roles; the clip is one animation
// (LoadOptions::clip, else the first) sampled at the rate its keys suggest, each frame holding the
// file's animated node rotations; `clips` names every animation. Called through the registry
// (io/formats.h), never directly by commands.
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
