// SPDX-License-Identifier: MIT
//
// The offline front of the retarget table: a whole clip through the same RetargetJob the server runs
// per frame.
#pragma once

#include <functional>
#include <string>

#include "rig/motion.h"
#include "rig/retarget_builder.h"
#include "rig/skeleton.h"

namespace animera {

// Called every so often with (frames done, frames total).
using Progress = std::function<void(size_t, size_t)>;

// Retargets every frame of `source` (a clip on the retarget's source skeleton). The result's
// root_positions hold the local translation of the joint the retarget moves (Motion::translated_joint).
Motion RetargetClip(const Retarget& retarget, const Motion& source, const Progress& progress = {});

}  // namespace animera
