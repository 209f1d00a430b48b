// SPDX-License-Identifier: MIT
//
// VMC out: each frame as a Performer sends it (sh-akira's VMC protocol, OSC 1.0 over UDP), in bundles
// of at most kMaxBundleBytes, as Virtual Motion Capture splits them:
//
//   /VMC/Ext/Root/Pos  "root" 0 0 0  0 0 0 1             first, in the first bundle
//   /VMC/Ext/Bone/Pos  name px py pz qx qy qz qw         one per target joint, in joint order
//   /VMC/Ext/OK 1, /VMC/Ext/T seconds, /VMC/Ext/Blend/Apply    last, in the last bundle
//
// Each bone's pose is local to its parent, in Unity space (left-handed, Y up, +Z forward, metres):
// converted from the character's own axis convention. Positions are the rest offsets, except the
// root-motion joint's, which carries the retargeted root translation. Names are the character's joint
// names as they are: a VRM receiver expects Unity's HumanBodyBones names and identity rest rotations,
// which the built-in character "unity" has. T is the source frame's arrival in seconds since the
// server started. Every bundle is built once, when the output is; a frame rewrites its floats in place.
#pragma once

#include <cstddef>
#include <memory>

#include "base/result.h"
#include "protocols/egress.h"

namespace animera::vmc {

inline constexpr size_t kMaxBundleBytes = 1200;

Result<std::unique_ptr<EgressEncoder>> MakeEncoder(const EncoderSetup& setup);

}  // namespace animera::vmc
