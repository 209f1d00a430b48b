// SPDX-License-Identifier: MIT
#include "engine/pose_board.h"

namespace animera::engine {
namespace {

constexpr size_t kRotationWords = Seqlock::WordsFor(sizeof(Quat));
constexpr size_t kRootWords = Seqlock::WordsFor(sizeof(Vec3));
// The rotations fill whole words, so one Store or Load moves them all.
static_assert(sizeof(Quat) % Seqlock::kWordBytes == 0);

}  // namespace

PoseTrack::PoseTrack(size_t joints) : joints_(joints), lock_(joints * kRotationWords + kRootWords) {}

void PoseTrack::Write(std::span<const Quat> rotations, Vec3 root_position) noexcept {
  const size_t n = rotations.size() < joints_ ? rotations.size() : joints_;
  lock_.BeginWrite();
  lock_.Store(0, std::as_bytes(rotations.first(n)));
  lock_.Store(joints_ * kRotationWords, std::as_bytes(std::span(&root_position, 1)));
  lock_.EndWrite();
}

bool PoseTrack::Read(std::vector<Quat>& rotations, Vec3& root_position, uint64_t& writes) const {
  rotations.resize(joints_);
  for (int attempt = 0; attempt < 8; ++attempt) {
    uint64_t sequence = 0;
    if (!lock_.BeginRead(sequence)) continue;
    if (sequence == 0) return false;
    lock_.Load(0, std::as_writable_bytes(std::span(rotations)));
    lock_.Load(joints_ * kRotationWords, std::as_writable_bytes(std::span(&root_position, 1)));
    if (lock_.EndRead(sequence)) {
      writes = sequence / 2;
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
