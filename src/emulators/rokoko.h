// SPDX-License-Identifier: MIT
//
// Rokoko Studio Live, imitated (emulator.h): each frame one datagram of the whole scene in JSON v3,
// LZ4-framed as Studio sends it by default, or plain JSON (Studio's "Json" choice in its custom
// streaming panel). Studio sends no skeleton: every joint's world rotation and position in every frame,
// against its Smartsuit T-pose, in Unity's axes.
#pragma once

#include <string>
#include <vector>

#include "emulators/emulator.h"

namespace animera::emulators {

inline constexpr uint16_t kRokokoPort = 14043;

// What a scene holds beyond the one actor, for tests.
struct RokokoScene {
  bool lz4 = true;                      // false: plain JSON
  std::vector<std::string> more_actors;  // more actors of these names, each the same pose 1 m further along +X
  bool face = false;                    // every actor with a face (hasFace and 52 blend shapes)
  size_t props = 0;                     // props in the scene
};

// The skeleton's joints must be named as Studio's body joints (a subset of them, the hip the root,
// each joint's parent Studio's) in Unity's axes and metres, as the built-in "rokoko" character is.
Result<std::unique_ptr<Emulator>> MakeRokoko(const Skeleton& skeleton, const Actor& actor);      // LZ4 frames
Result<std::unique_ptr<Emulator>> MakeRokokoJson(const Skeleton& skeleton, const Actor& actor);  // plain JSON
Result<std::unique_ptr<Emulator>> MakeRokokoScene(const Skeleton& skeleton, const Actor& actor, const RokokoScene& scene);

}  // namespace animera::emulators
