// SPDX-License-Identifier: MIT
//
// OptiTrack Motive, imitated (emulator.h): one skeleton streamed over NatNet. It answers a client's
// NAT_CONNECT with NAT_SERVERINFO and NAT_REQUEST_MODELDEF with NAT_MODELDEF (Answer, on the socket
// `play` binds with --from: Motive's command port), sends the same NAT_MODELDEF as its description (so a
// listener that asks nothing learns the skeleton too) and streams NAT_FRAMEOFDATA to the data address.
#pragma once

#include <cstdint>

#include "emulators/emulator.h"

namespace animera::emulators {

inline constexpr uint16_t kNatNetDataPort = 1511;

struct NatNetOptions {
  uint8_t major = 4, minor = 2;  // the NatNet version streamed: 2.0 to 4.2
  bool local = false;            // Motive's "Local" skeleton coordinates; else global (world) bones
};

// The actor is the skeleton (its name and id); NatNet 4.2, global coordinates.
Result<std::unique_ptr<Emulator>> MakeNatNet(const Skeleton& skeleton, const Actor& actor);
Result<std::unique_ptr<Emulator>> MakeNatNet(const Skeleton& skeleton, const Actor& actor, const NatNetOptions& options);

}  // namespace animera::emulators
