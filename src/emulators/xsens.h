// SPDX-License-Identifier: MIT
//
// Xsens MVN's network streamer, imitated (emulator.h): one character's meta data (its name), its
// T-pose (segment origins, then the points of its tips) and, per frame, one quaternion pose datagram
// of every segment's global position and rotation, big-endian, to MVN's port.
#pragma once

#include "emulators/emulator.h"

namespace animera::emulators {

inline constexpr uint16_t kXsensPort = 9763;

// How the datagrams are written. The defaults are what MVN sends; the others are MVN's settings and
// behaviours a receiver must also take, for tests.
struct XsensStreamOptions {
  size_t segments_per_datagram = 0;  // 0: a sample in one datagram; else split into datagrams of at most this many
  bool centimetres = false;          // positions in centimetres, as the specification has them, not metres
  bool unity = false;                // Unity3D poses (type 05: local, Unity's axes and order) instead of quaternion poses
};

// The skeleton must be MVN's: the 23 body segments, or those and the 40 finger segments, named,
// ordered and parented as the built-in "xsens" character is, every rest rotation identity.
Result<std::unique_ptr<Emulator>> MakeXsens(const Skeleton& skeleton, const Actor& actor);
Result<std::unique_ptr<Emulator>> MakeXsensWith(const Skeleton& skeleton, const Actor& actor, const XsensStreamOptions& options);

}  // namespace animera::emulators
