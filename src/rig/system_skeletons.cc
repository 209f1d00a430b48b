// SPDX-License-Identifier: MIT
#include "rig/system_skeletons.h"

#include "rig/axis_skeleton.h"
#include "rig/mocopi_skeleton.h"
#include "rig/rokoko_skeleton.h"
#include "rig/xsens_skeleton.h"
#include "rig/natnet_skeleton.h"

namespace animera {

std::span<const SystemSkeleton> SystemSkeletons() {
  static const SystemSkeleton kRows[] = {
      {"mocopi", "Sony mocopi (27 bones)", &MocopiSkeleton, MocopiFamily()},
      {"xsens", "Xsens MVN (23 segments)", &XsensSkeleton, XsensFamily()},
      {"axis", "Noitom Axis Neuron (59 bones)", &AxisSkeleton, AxisFamily()},
      {"natnet", "OptiTrack Motive (21 bones)", &NatNetSkeleton, NatNetFamily()},
      {"rokoko", "Rokoko Studio actor (51 joints: body and fingers)", &RokokoSkeleton, RokokoFamily()},
  };
  return kRows;
}

}  // namespace animera
