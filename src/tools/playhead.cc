// SPDX-License-Identifier: MIT
#include "tools/playhead.h"

#include <algorithm>
#include <cmath>

namespace animera::tools {

Playhead::Playhead(size_t frames) : frames_(frames), last_(frames - 1) {}

size_t Playhead::Clamp(int64_t frame) const {
  return static_cast<size_t>(std::clamp<int64_t>(frame, static_cast<int64_t>(first_), static_cast<int64_t>(last_)));
}

void Playhead::Apply(const PlayerCommand& command) {
  switch (command.kind) {
    case PlayerCommand::Kind::kPlay: playing_ = true; break;
    case PlayerCommand::Kind::kPause: playing_ = false; break;
    case PlayerCommand::Kind::kSeek: position_ = static_cast<double>(Clamp(command.frame)); break;
    case PlayerCommand::Kind::kStep: {
      // From the frame on screen (the one sent last), not the one due next.
      playing_ = false;
      const auto span = static_cast<int64_t>(last_ - first_ + 1);
      const int64_t offset = static_cast<int64_t>(sent_) - static_cast<int64_t>(first_) + command.frame;
      position_ = static_cast<double>(first_ + static_cast<size_t>(((offset % span) + span) % span));
      break;
    }
    case PlayerCommand::Kind::kSpeed:
      if (command.speed > 0 && std::isfinite(command.speed)) speed_ = command.speed;
      break;
    case PlayerCommand::Kind::kLoop: {
      const auto end = static_cast<int64_t>(frames_ - 1);
      const int64_t first = std::clamp<int64_t>(command.frame, 0, end), last = std::clamp<int64_t>(command.last, 0, end);
      if (first > last) break;
      first_ = static_cast<size_t>(first), last_ = static_cast<size_t>(last);
      if (position_ < static_cast<double>(first_) || position_ >= static_cast<double>(last_ + 1)) position_ = static_cast<double>(first_);
      break;
    }
  }
}

size_t Playhead::Next(bool* wrapped) {
  sent_ = static_cast<size_t>(position_);
  if (wrapped != nullptr) *wrapped = false;
  if (!playing_) return sent_;
  position_ += speed_;
  const double end = static_cast<double>(last_ + 1), span = static_cast<double>(last_ - first_ + 1);
  if (position_ >= end) {
    position_ = static_cast<double>(first_) + std::fmod(position_ - end, span);
    if (wrapped != nullptr) *wrapped = true;
  }
  return sent_;
}

PlayerPosition Playhead::Position() const {
  return {sent_, frames_, first_, last_, speed_, playing_ ? 1u : 0u};
}

}  // namespace animera::tools
