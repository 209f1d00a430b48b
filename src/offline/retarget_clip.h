// SPDX-License-Identifier: MIT
//
// The offline front of the rig table: a whole clip through the same RetargetJob the server runs per
// frame, and the CSV writer for the result.
#pragma once

#include <functional>
#include <string>

#include "io/motion.h"
#include "rig/rig_builder.h"
#include "rig/skeleton.h"

namespace animera {

// Called every so often with (frames done, frames total).
using Progress = std::function<void(size_t, size_t)>;

// Retargets every frame of `source` (a clip on the rig's source skeleton). The result's root_positions
// hold the local translation of the joint the rig moves (Motion::translated_joint).
Motion RetargetClip(const Rig& rig, const Motion& source, const Progress& progress = {});

// CSV with the header `frame,joint,qx,qy,qz,qw,px,py,pz`: one row per target joint per frame, rotation
// and translation local to the joint's parent (the rest offset, except for the translated joint).
std::string FormatRetargetCsv(const Skeleton& target, const Motion& motion);

}  // namespace animera
