// SPDX-License-Identifier: MIT
//
// A VMC performer app, imitated for `animera bench latency --source vmc`: each frame of the built-in
// "unity" character (Unity's humanoid, VMC's bone names, Unity space) as Virtual Motion Capture streams
// it, in OSC bundles of at most 1200 bytes: /VMC/Ext/Root/Pos first, a /VMC/Ext/Bone/Pos per bone (its
// local position and rotation; the Hips carry the root motion), then /VMC/Ext/OK, /VMC/Ext/T and
// /VMC/Ext/Blend/Apply in the last bundle. VMC has no skeleton definition: Describe sends nothing, the
// decoder learns the bones from the frames.
//
// Unlike the rows of emulators/, it writes its bundles with protocols/osc, the OSC code the VMC decoder
// reads them with: a benchmark's source, not a check of the decoder (tests/osc_liblo_test.cc checks the OSC
// code against liblo).
//
// Frame path: Encode reuses the buffers of `out` and allocates nothing once they have grown.
#pragma once

#include <memory>

#include "base/result.h"
#include "emulators/emulator.h"
#include "rig/skeleton.h"

namespace animera::bench {

inline constexpr uint16_t kVmcPerformerPort = 39539;

// Fails for a skeleton with a bone name OSC cannot carry (one with a NUL).
Result<std::unique_ptr<emulators::Emulator>> MakeVmcPerformer(const Skeleton& character, const emulators::Actor& actor);

}  // namespace animera::bench
