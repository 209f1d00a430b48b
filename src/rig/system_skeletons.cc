// SPDX-License-Identifier: MIT
#include "rig/system_skeletons.h"

#include "rig/mocopi_skeleton.h"
#include "rig/rokoko_skeleton.h"

namespace animera {

std::span<const SystemSkeleton> SystemSkeletons() {
  static const SystemSkeleton kRows[] = {
      {"mocopi", "Sony mocopi (27 bones)", &MocopiSkeleton, MocopiFamily()},
      {"rokoko", "Rokoko Studio actor (51 joints: body and fingers)", &RokokoSkeleton, RokokoFamily()},
  };
  return kRows;
}

}  // namespace animera
