// SPDX-License-Identifier: MIT
//
// Where a player is in its clip, driven by a page's commands (base/player_control.h), without sockets,
// threads or clocks: the player asks Next() once per frame it sends, at its fixed rate, and sends that
// frame of the clip. Playing, the position moves on by the speed each time (2: every other frame; 0.5:
// each frame twice) and wraps from the loop range's last frame to its first; paused, it stays, so the
// same frame goes out again at the rate and the server keeps the stream alive with the pose held.
// Positions are whole frames plus a fraction; Next() sends the whole part, so a seek to N sends exactly
// frame N.
#pragma once

#include <cstddef>
#include <cstdint>

#include "base/player_control.h"

namespace animera::tools {

class Playhead {
 public:
  explicit Playhead(size_t frames);  // frames > 0

  // A command from the page, applied at once; frames and ranges are clamped into the clip.
  void Apply(const PlayerCommand& command);
  // The frame to send now; then moves on when playing. `wrapped`: it went past the loop's end.
  size_t Next(bool* wrapped = nullptr);
  // After Next(): the frame it returned, and how the playhead goes on.
  PlayerPosition Position() const;

 private:
  size_t Clamp(int64_t frame) const;  // into [first_, last_]
  size_t frames_;
  size_t first_ = 0, last_;  // the loop range, inclusive
  double position_ = 0;      // in frames, within [first_, last_ + 1)
  size_t sent_ = 0;
  double speed_ = 1;
  bool playing_ = true;
};

}  // namespace animera::tools
