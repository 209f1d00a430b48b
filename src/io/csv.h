// SPDX-License-Identifier: MIT
//
// Retargeted motion as CSV, for spreadsheets and scripts.
#pragma once

#include <string>

#include "rig/motion.h"
#include "rig/skeleton.h"

namespace animera {

// CSV with the header `frame,joint,qx,qy,qz,qw,px,py,pz`: one row per target joint per frame, rotation
// and translation local to the joint's parent (the rest offset, except for the translated joint).
std::string FormatRetargetCsv(const Skeleton& target, const Motion& motion);

}  // namespace animera
