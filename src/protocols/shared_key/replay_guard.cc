// SPDX-License-Identifier: MIT
#include "protocols/shared_key/replay_guard.h"

#include <iterator>

namespace animera {

ReplayGuard::ReplayGuard(uint64_t start_ns, uint64_t freshness_ns) : start_ns_(start_ns), freshness_ns_(freshness_ns) {
  senders_.reserve(kCapacity);  // no rehash on the frame path
}

bool ReplayGuard::Timely(uint64_t time_ns, uint64_t now_ns) const {
  if (time_ns < start_ns_) return false;
  return time_ns <= now_ns ? now_ns - time_ns <= freshness_ns_ : time_ns - now_ns <= freshness_ns_;
}

ReplayGuard::Verdict ReplayGuard::Admit(std::span<const uint8_t, SharedKey::kNonceSize> nonce, uint64_t now_ns) {
  const SharedKey::Nonce n = SharedKey::ReadNonce(nonce);
  if (!Timely(n.time_ns, now_ns)) return Verdict::kUntimely;
  auto it = senders_.find(n.sender);
  if (it == senders_.end()) {
    if (senders_.size() >= kCapacity) return Verdict::kUntimely;
    it = senders_.emplace(n.sender, Window{}).first;
    it->second.newest = n.counter;
  } else {
    Window& w = it->second;
    if (n.counter > w.newest) {
      // Counters skipped over are unseen: clear their bits (all of them after a jump of a window or more).
      const uint64_t ahead = n.counter - w.newest;
      if (ahead >= kWindow) {
        w.seen.fill(0);
      } else {
        for (uint64_t c = w.newest + 1; c != n.counter; ++c) w.seen[(c % kWindow) / 64] &= ~(uint64_t{1} << (c % 64));
      }
      w.newest = n.counter;
    } else {
      if (w.newest - n.counter >= kWindow) return Verdict::kReplayed;
      if (w.seen[(n.counter % kWindow) / 64] & (uint64_t{1} << (n.counter % 64))) return Verdict::kReplayed;
    }
  }
  Window& w = it->second;
  w.seen[(n.counter % kWindow) / 64] |= uint64_t{1} << (n.counter % 64);
  if (n.time_ns > w.newest_time) w.newest_time = n.time_ns;
  return Verdict::kFresh;
}

void ReplayGuard::Expire(uint64_t now_ns) {
  for (auto it = senders_.begin(); it != senders_.end();) {
    it = Timely(it->second.newest_time, now_ns) || it->second.newest_time > now_ns ? std::next(it) : senders_.erase(it);
  }
}

}  // namespace animera
