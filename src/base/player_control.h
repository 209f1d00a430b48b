// SPDX-License-Identifier: MIT
//
// The channel between a page and the player that feeds `animera view`: commands one way, the player's
// position the other, between two threads that never wait for each other. Commands go through an
// SpscRing (one producer, the viewer's thread; one consumer, the player's), refused when it is full;
// the position is a Seqlock the player writes after each frame it sends and the viewer copies at its
// tick. Neither side allocates once the channel is built.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <type_traits>

#include "base/seqlock.h"
#include "base/spsc_ring.h"

namespace animera {

struct PlayerCommand {
  enum class Kind : uint8_t {
    kPlay,   // advance from where it is
    kPause,  // send the frame it is on again and again
    kSeek,   // to `frame` (clamped into the loop range); playing or paused as before
    kStep,   // pause, then `frame` (+1 or -1) frames on, wrapping within the loop range
    kSpeed,  // `speed` frames of the clip per frame sent
    kLoop,   // play frames [frame, last] only (last clamped to the clip's last frame)
  };
  Kind kind = Kind::kPlay;
  int64_t frame = 0;
  int64_t last = 0;
  double speed = 1;
};

// What the player is doing: the frame it sent last, of how many, and how it goes on.
struct PlayerPosition {
  uint64_t frame = 0;
  uint64_t frames = 0;  // 0: nothing played yet
  uint64_t loop_first = 0, loop_last = 0;
  double speed = 1;
  uint64_t playing = 1;  // a whole word, so the struct has no padding to copy
};
static_assert(std::is_trivially_copyable_v<PlayerPosition> && sizeof(PlayerPosition) == 6 * sizeof(uint64_t));

class PlayerControl {
 public:
  static constexpr size_t kCommands = 16;  // a page sends one per click or key press

  PlayerControl() : commands_(kCommands, sizeof(PlayerCommand)), position_(Seqlock::WordsFor(sizeof(PlayerPosition))) {}

  // The viewer's thread: false when the ring is full (the player is not taking them).
  bool Send(const PlayerCommand& command) {
    return commands_.TryPush({reinterpret_cast<const uint8_t*>(&command), sizeof command});
  }
  // The player's thread: the oldest command not yet taken; false when there is none.
  bool Receive(PlayerCommand& command) {
    const std::span<const uint8_t> record = commands_.Front();
    if (record.size() != sizeof command) return false;
    std::memcpy(&command, record.data(), sizeof command);
    commands_.Pop();
    return true;
  }

  // The player's thread.
  void Publish(const PlayerPosition& position) {
    position_.BeginWrite();
    position_.Store(0, std::as_bytes(std::span(&position, 1)));
    position_.EndWrite();
  }
  // Any thread: copies the position last published into `p` (frames 0 before the first) and returns
  // true. A copy torn by a write is taken again; when a write overlaps every try (the player's thread
  // descheduled in the middle of one, for as long as the scheduler keeps it off), it returns false
  // and leaves `p` as it was, so a caller keeps what it showed rather than a "no player" it made up.
  bool Read(PlayerPosition& p) const {
    for (int tries = 0; tries < 64; ++tries) {
      uint64_t sequence = 0;
      if (!position_.BeginRead(sequence)) continue;
      PlayerPosition copy;
      position_.Load(0, std::as_writable_bytes(std::span(&copy, 1)));
      if (position_.EndRead(sequence)) {
        p = copy;
        return true;
      }
    }
    return false;
  }

 private:
  friend struct PlayerControlTestAccess;  // holds a write open, as a descheduled player would
  SpscRing commands_;
  Seqlock position_;
};

}  // namespace animera
