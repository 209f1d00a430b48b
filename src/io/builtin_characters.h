// SPDX-License-Identifier: MIT
//
// The built-in characters as files, which LoadCharacter (io/formats.h) finds by name and reads like any
// other: those compiled in from characters/ (io/embedded_files.h), and "unity", Unity's humanoid
// (rig/unity_humanoid.h), and the mocap systems' skeletons (rig/system_skeletons.h: "mocopi"...), written
// as .skel text, so that their bones are written down once, in rig.
#pragma once

#include <span>

#include "io/embedded_files.h"

namespace animera {

// humanik.skel, ipi.bvh, cmu.bvh, unity.skel, then one .skel per mocap system. Made once, on first use (thread-safe).
std::span<const EmbeddedFile> BuiltinCharacterFiles();

}  // namespace animera
