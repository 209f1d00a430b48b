// SPDX-License-Identifier: MIT
//
// One frame through one retarget table: source local rotations in, target local rotations out. A plain
// struct of spans that owns nothing; Run() validates, then allocates nothing, throws nothing, and
// takes no locks, so it is safe in the frame loop and from many threads on the same table.
#pragma once

#include <span>

#include "math/quat.h"
#include "kernel/retarget_table.h"

namespace animera {

struct RetargetJob {
  const RetargetTable* table = nullptr;
  std::span<const Quat> source;  // source local rotations, source joint order (x,y,z,w, as on the wire)
  Vec3 source_root_translation{0.0f};  // the source root joint's local translation
  std::span<Quat> target;        // out: target local rotations, target joint order; must not overlap source
  Vec3* target_root_translation = nullptr;  // out, optional: local translation of table->root.target_joint

  // True when the table is set and the spans have its joint counts.
  bool Validate() const;
  // Validate(), then compute. Returns false (and writes nothing) when invalid.
  bool Run() const;
};

}  // namespace animera
