// SPDX-License-Identifier: MIT
#include "rig/retarget_clip.h"

#include "kernel/retarget_job.h"

namespace animera {

Motion RetargetClip(const Retarget& retarget, const Motion& source, const Progress& progress) {
  const RetargetTable& table = retarget.table;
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

}  // namespace animera
