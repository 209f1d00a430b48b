// SPDX-License-Identifier: MIT
#include "io/csv.h"

#include <cstdio>

namespace animera {

std::string FormatRetargetCsv(const Skeleton& target, const Motion& motion) {
  std::string csv = "frame,joint,qx,qy,qz,qw,px,py,pz\n";
  csv.reserve(csv.size() + motion.rotations.size() * 96);
  char row[512];
  for (size_t f = 0; f < motion.frame_count(); ++f) {
    const std::span<const Quat> frame = motion.Frame(f);
    for (size_t j = 0; j < target.size(); ++j) {
      const Quat& q = frame[j];
      const Vec3 p = j == motion.translated_joint ? motion.root_positions[f] : target[j].offset;
      std::snprintf(row, sizeof row, "%zu,%s,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", f, target[j].name.c_str(), q.x,
                    q.y, q.z, q.w, p.x, p.y, p.z);
      csv += row;
    }
  }
  return csv;
}

}  // namespace animera
