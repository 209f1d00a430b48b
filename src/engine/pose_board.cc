// SPDX-License-Identifier: MIT
#include "engine/pose_board.h"

#include <bit>

namespace animera::engine {

PoseTrack::PoseTrack(size_t joints)
    : joints_(joints), words_count_(joints * 4 + 3), words_(new std::atomic<uint32_t>[joints * 4 + 3]) {
  for (size_t i = 0; i < words_count_; ++i) words_[i].store(0, std::memory_order_relaxed);
}

void PoseTrack::Write(std::span<const Quat> rotations, Vec3 root_position) noexcept {
  // The seqlock's writer: odd while writing, the words stored relaxed between two fences, so a reader
  // that saw the same even count before and after its copy has a whole pose.
  const uint64_t s = sequence_.load(std::memory_order_relaxed);
  sequence_.store(s + 1, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  const size_t n = rotations.size() < joints_ ? rotations.size() : joints_;
  for (size_t j = 0; j < n; ++j) {
    const Quat& q = rotations[j];
    words_[j * 4 + 0].store(std::bit_cast<uint32_t>(q.x), std::memory_order_relaxed);
    words_[j * 4 + 1].store(std::bit_cast<uint32_t>(q.y), std::memory_order_relaxed);
    words_[j * 4 + 2].store(std::bit_cast<uint32_t>(q.z), std::memory_order_relaxed);
    words_[j * 4 + 3].store(std::bit_cast<uint32_t>(q.w), std::memory_order_relaxed);
  }
  for (size_t k = 0; k < 3; ++k) words_[joints_ * 4 + k].store(std::bit_cast<uint32_t>(root_position[static_cast<int>(k)]), std::memory_order_relaxed);
  sequence_.store(s + 2, std::memory_order_release);
}

bool PoseTrack::Read(std::vector<Quat>& rotations, Vec3& root_position, uint64_t& writes) const {
  rotations.resize(joints_);
  for (int attempt = 0; attempt < 8; ++attempt) {
    const uint64_t before = sequence_.load(std::memory_order_acquire);
    if (before == 0) return false;
    if (before & 1) continue;
    for (size_t j = 0; j < joints_; ++j) {
      rotations[j] = Quat{std::bit_cast<float>(words_[j * 4 + 0].load(std::memory_order_relaxed)),
                          std::bit_cast<float>(words_[j * 4 + 1].load(std::memory_order_relaxed)),
                          std::bit_cast<float>(words_[j * 4 + 2].load(std::memory_order_relaxed)),
                          std::bit_cast<float>(words_[j * 4 + 3].load(std::memory_order_relaxed))};
    }
    for (int k = 0; k < 3; ++k) root_position[k] = std::bit_cast<float>(words_[joints_ * 4 + static_cast<size_t>(k)].load(std::memory_order_relaxed));
    std::atomic_thread_fence(std::memory_order_acquire);
    if (sequence_.load(std::memory_order_relaxed) == before) {
      writes = before / 2;
      return true;
    }
  }
  return false;
}

PoseBoard::PoseBoard(uint64_t interval_ns) : interval_ns_(interval_ns), scene_(std::make_shared<const ObservedScene>()) {}

std::shared_ptr<const ObservedScene> PoseBoard::Scene() const {
  std::lock_guard lock(mutex_);
  return scene_;
}

void PoseBoard::Publish(ObservedScene scene) {
  auto next = std::make_shared<ObservedScene>(std::move(scene));
  std::lock_guard lock(mutex_);
  next->version = scene_->version + 1;
  scene_ = std::move(next);
}

}  // namespace animera::engine
