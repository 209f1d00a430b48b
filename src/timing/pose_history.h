// SPDX-License-Identifier: MIT
//
// The last few poses of one stream, oldest first, each at its instant on one timeline (nanoseconds).
// All storage is allocated by the constructor; Push, Shift and the accessors allocate nothing. A pose
// not newer than the newest one is refused: the history only moves forward.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "math/quat.h"

namespace animera::timing {

struct PoseView {
  int64_t time_ns = 0;
  std::span<const Quat> rotations;  // local to the parent, one per joint
  Vec3 root{0.0f};                  // the root joint's translation
};

class PoseHistory {
 public:
  PoseHistory(size_t joints, size_t capacity);

  size_t joints() const { return joints_; }
  size_t capacity() const { return times_.size(); }
  size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }

  // Copies a pose in, dropping the oldest when full. False (nothing kept) when `time_ns` is not after the
  // newest pose's, or the joint count differs.
  bool Push(int64_t time_ns, std::span<const Quat> rotations, Vec3 root);
  // Moves every pose's instant by `delta_ns` (the timeline's origin changed).
  void Shift(int64_t delta_ns);
  void Clear() { size_ = 0; }

  // i = 0 is the oldest, size() - 1 the newest.
  PoseView at(size_t i) const;
  PoseView newest() const { return at(size_ - 1); }
  PoseView oldest() const { return at(0); }

 private:
  size_t Slot(size_t i) const { return (first_ + i) % times_.size(); }

  size_t joints_;
  size_t first_ = 0, size_ = 0;
  std::vector<int64_t> times_;
  std::vector<Vec3> roots_;
  std::vector<Quat> rotations_;  // capacity * joints
};

}  // namespace animera::timing
