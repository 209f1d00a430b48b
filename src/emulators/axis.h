// SPDX-License-Identifier: MIT
//
// Noitom Axis Neuron's BVH broadcast, imitated (emulator.h): one datagram per frame to UDP 7002, each
// the avatar's 59 bones as BVH channel values. Binary by default, the 64-byte header of Axis Neuron
// 3.8's manual (avatar index and name, frame number) with displacement, as axis-streamer's instructions
// set it up; the options give the SDK's header, the string form, no displacement, the reference bone, and
// macOS's split of a frame into 1024-byte datagrams. Nothing describes the skeleton: receivers know it.
#pragma once

#include <cstddef>

#include "emulators/emulator.h"

namespace animera::emulators {

inline constexpr uint16_t kAxisPort = 7002;

struct AxisOptions {
  enum class Form { kBinary, kText };
  enum class Header { kV11, kSdk };
  Form form = Form::kBinary;
  Header header = Header::kV11;  // binary only
  bool displacement = true;      // every bone's position before its rotation, else the Hips' alone
  bool reference = false;        // a reference bone (at the origin, unrotated) before the Hips
  size_t split_at = 0;           // datagrams of at most this many bytes (macOS: 1024); 0: one per frame
};

// Binary, the v11 header, with displacement, one datagram per frame.
Result<std::unique_ptr<Emulator>> MakeAxis(const Skeleton& skeleton, const Actor& actor);
Result<std::unique_ptr<Emulator>> MakeAxisWith(const Skeleton& skeleton, const Actor& actor, const AxisOptions& options);

}  // namespace animera::emulators
