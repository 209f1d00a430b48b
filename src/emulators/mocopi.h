// SPDX-License-Identifier: MIT
//
// Sony's mocopi app, imitated (emulator.h): the skeleton definition and the frames it streams, one avatar
// per destination port.
#pragma once

#include "emulators/emulator.h"

namespace animera::emulators {

inline constexpr uint16_t kMocopiPort = 12351;

Result<std::unique_ptr<Emulator>> MakeMocopi(const Skeleton& skeleton, const Actor& actor);

}  // namespace animera::emulators
