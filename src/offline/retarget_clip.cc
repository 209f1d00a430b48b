// SPDX-License-Identifier: MIT
#include "offline/retarget_clip.h"

#include <cstdio>

#include "kernel/retarget_job.h"

namespace animera {

Motion RetargetClip(const Rig& rig, const Motion& source, const Progress& progress) {
  const RigTable& table = rig.table;
  Motion out;
  out.frame_time = source.frame_time;
  out.joint_count = table.target_joint_count;
  out.translated_joint = table.root.target_joint >= 0 ? static_cast<size_t>(table.root.target_joint) : 0;
  const size_t frames = source.frame_count();
  out.rotations.resize(frames * out.joint_count);
  out.root_positions.resize(frames);
  const size_t every = frames / 100 + 1;
  for (size_t f = 0; f < frames; ++f) {
    RetargetJob job{&table, source.Frame(f), source.root_positions[f], out.Frame(f),
                    table.root.target_joint >= 0 ? &out.root_positions[f] : nullptr};
    job.Run();
    if (table.root.target_joint < 0) out.root_positions[f] = Vec3(0.0f);
    if (progress && (f % every == 0 || f + 1 == frames)) progress(f + 1, frames);
  }
  return out;
}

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
