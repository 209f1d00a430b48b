// SPDX-License-Identifier: MIT
//
// `animera bench contacts`: what contact-aware retargeting does for feet, on real captures onto
// characters whose proportions differ from the actor's, rotation copy and contacts on side by side.
//
// Per capture (01_01, 01_03, Boxing_Toes) and character (the built-in humanik; humanik with legs 1.3x
// and 0.75x as long; castle-game-engine-doc's avatar.gltf and knight.gltf when installed), both
// retargets run offline over the whole clip (the code the server runs per frame). The source's
// contacts are the contacts pass's own detection (a point, ankle or toe, low and slow over the floor
// estimate), the same frames for both. Figures, each on the target:
//   skate        per contact (a run of frames with one point in source contact), the horizontal travel
//                of that point summed over the run: cm and % of the target's leg length; p50/p95/max
//   height       per frame in contact, |height of the point above the floor - its rest height|, cm
//   penetration  % of frames where an ankle or toe is more than 0.5 cm below its rest height over the floor
//   off_legs     the largest change of a bone's world direction outside the legs, degrees (must be 0)
// The floor under each retarget is the source floor estimate times that retarget's root scale.
#pragma once

#include <string>
#include <vector>

#include "base/result.h"
#include "rig/retarget_builder.h"

namespace animera::bench {

struct ContactsBenchOptions {
  std::string capture_dir = "/usr/share/assimp/models/BVH";
  std::string castle_dir = "/usr/share/doc/castle-game-engine-doc/examples/fps_game/data";
  double blend_seconds = RetargetOptions{}.contact_blend_seconds;  // contacts on's blend in and out
  bool quick = false;  // one capture onto one character: a smoke run
};

// The table, then one JSON object with every figure (the last line).
Result<std::string> RunContactsBench(const ContactsBenchOptions& options);

}  // namespace animera::bench
