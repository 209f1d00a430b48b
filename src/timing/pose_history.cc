// SPDX-License-Identifier: MIT
#include "timing/pose_history.h"

#include <algorithm>
#include <cassert>

namespace animera::timing {

PoseHistory::PoseHistory(size_t joints, size_t capacity)
    : joints_(joints), times_(std::max<size_t>(capacity, 2)), roots_(times_.size()), rotations_(times_.size() * joints) {}

bool PoseHistory::Push(int64_t time_ns, std::span<const Quat> rotations, Vec3 root) {
  if (rotations.size() != joints_) return false;
  if (size_ > 0 && time_ns <= times_[Slot(size_ - 1)]) return false;
  size_t slot;
  if (size_ == times_.size()) {
    slot = first_;
    first_ = Slot(1);
  } else {
    slot = Slot(size_);
    ++size_;
  }
  times_[slot] = time_ns;
  roots_[slot] = root;
  std::copy(rotations.begin(), rotations.end(), rotations_.begin() + static_cast<ptrdiff_t>(slot * joints_));
  return true;
}

void PoseHistory::Shift(int64_t delta_ns) {
  for (size_t i = 0; i < size_; ++i) times_[Slot(i)] += delta_ns;
}

PoseView PoseHistory::at(size_t i) const {
  assert(i < size_);
  const size_t slot = Slot(i);
  return PoseView{times_[slot], std::span<const Quat>(rotations_.data() + slot * joints_, joints_), roots_[slot]};
}

}  // namespace animera::timing
