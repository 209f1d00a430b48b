// SPDX-License-Identifier: MIT
//
// Per-stream sequence tracking: the protocol's ordering rules, shared by the server (for source frames)
// and the subscriber (for target frames). Decides whether an arriving frame is the newest of its
// stream, a duplicate or a late arrival, and counts the frames that never arrived in order. Pure arithmetic on
// (session, sequence) pairs: no sockets, no clock, no allocation, O(1) per frame, one tracker per stream,
// not thread-safe (the receive loop owns it).
//
// Rules, for a frame (session, sequence):
//   - The first frame (after construction or Reset) is accepted: no gap, restart = false.
//   - A session other than the current one is a sender restart: accepted with restart = true and no
//     gap, and it becomes the current session. The replaced session is retired: its frames arriving
//     later (reordered behind the restart) are stale. The last kRetiredSessions sessions are
//     remembered; a session older than that would be taken as a restart again, which needs that many
//     restarts within one reordering delay.
//   - Within the current session, against the newest accepted sequence `last`:
//       sequence == last         duplicate
//       sequence <  last         stale, unless last - sequence > reset_window: a sender that started
//                                again without a new session (accepted, restart = true, no gap)
//       sequence == last + 1     accepted, gap 0
//       sequence >  last + 1     accepted, gap = sequence - last - 1 (frames missing so far; one that
//                                arrives later is then counted stale, so reordering shows in both)
//   - Sequence 0 is an ordinary value; a stream may start at any sequence without a gap.
//   - Wrap-around of the 64-bit sequence is not handled specially (2^64 frames: 584 million years at
//     1 kHz); a wrap from 2^64 - 1 to a small value would read as an in-session restart.
//   - A sender that restarts in the same session after fewer than reset_window frames has its new
//     frames dropped as stale until they pass the old sequence: senders must pick a new session per run.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace animera {

struct SequenceVerdict {
  enum class Kind { kAccept, kDuplicate, kStale };
  Kind kind = Kind::kAccept;
  uint64_t gap = 0;      // kAccept only: frames of the session skipped over by this one
  bool restart = false;  // kAccept only: a new session, or a sequence reset within the session
};

class SequenceTracker {
 public:
  static constexpr size_t kRetiredSessions = 4;

  // reset_window: how far a sequence may fall behind the newest before it is taken as a restart of the
  // sender rather than a late frame. Reordering deeper than this reads as a restart.
  explicit SequenceTracker(uint64_t reset_window = 10000) : reset_window_(reset_window) {}

  SequenceVerdict Observe(uint64_t session, uint64_t sequence);

  // Totals since construction or Reset. Every observed frame is exactly one of accepted, duplicates
  // or stale; restarts are among the accepted; gaps is the sum of the accepted frames' gaps.
  uint64_t accepted() const { return accepted_; }
  uint64_t duplicates() const { return duplicates_; }
  uint64_t stale() const { return stale_; }
  uint64_t gaps() const { return gaps_; }
  uint64_t restarts() const { return restarts_; }

  bool started() const { return started_; }         // a frame has been accepted
  uint64_t session() const { return session_; }     // of the newest accepted frame; 0 before the first
  uint64_t last_sequence() const { return last_; }  // of the newest accepted frame; 0 before the first
  uint64_t reset_window() const { return reset_window_; }

  // Back to the state of a new tracker with the same reset window: no stream state, totals zero.
  void Reset();

 private:
  SequenceVerdict Accept(uint64_t session, uint64_t sequence, uint64_t gap, bool restart);
  bool IsRetired(uint64_t session) const;

  uint64_t reset_window_;
  bool started_ = false;
  uint64_t session_ = 0;
  uint64_t last_ = 0;
  std::array<uint64_t, kRetiredSessions> retired_{};
  size_t retired_count_ = 0;  // valid entries in retired_, at most kRetiredSessions
  size_t retired_next_ = 0;   // the slot the next retired session overwrites
  uint64_t accepted_ = 0, duplicates_ = 0, stale_ = 0, gaps_ = 0, restarts_ = 0;
};

}  // namespace animera
