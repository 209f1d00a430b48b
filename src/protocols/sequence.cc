// SPDX-License-Identifier: MIT
#include "protocols/sequence.h"

#include <algorithm>

namespace animera {

SequenceVerdict SequenceTracker::Observe(uint64_t session, uint64_t sequence) {
  using Kind = SequenceVerdict::Kind;
  if (!started_) return Accept(session, sequence, 0, false);
  if (session != session_) {
    // A frame of a session we replaced was overtaken by its successor's first frame; taking it as a
    // restart would flip the stream back to the old run and then forward again.
    if (IsRetired(session)) {
      ++stale_;
      return {Kind::kStale, 0, false};
    }
    retired_[retired_next_] = session_;
    retired_next_ = (retired_next_ + 1) % kRetiredSessions;
    retired_count_ = std::min(retired_count_ + 1, kRetiredSessions);
    return Accept(session, sequence, 0, true);
  }
  if (sequence == last_) {
    ++duplicates_;
    return {Kind::kDuplicate, 0, false};
  }
  if (sequence < last_) {
    if (last_ - sequence > reset_window_) return Accept(session, sequence, 0, true);
    ++stale_;
    return {Kind::kStale, 0, false};
  }
  // sequence > last_ here, so the subtraction cannot wrap.
  return Accept(session, sequence, sequence - last_ - 1, false);
}

SequenceVerdict SequenceTracker::Accept(uint64_t session, uint64_t sequence, uint64_t gap, bool restart) {
  started_ = true;
  session_ = session;
  last_ = sequence;
  ++accepted_;
  gaps_ += gap;
  if (restart) ++restarts_;
  return {SequenceVerdict::Kind::kAccept, gap, restart};
}

bool SequenceTracker::IsRetired(uint64_t session) const {
  return std::find(retired_.begin(), retired_.begin() + static_cast<std::ptrdiff_t>(retired_count_), session) !=
         retired_.begin() + static_cast<std::ptrdiff_t>(retired_count_);
}

void SequenceTracker::Reset() { *this = SequenceTracker(reset_window_); }

}  // namespace animera
