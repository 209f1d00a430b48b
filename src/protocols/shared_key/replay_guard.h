// SPDX-License-Identifier: MIT
//
// Keyed datagrams taken once: the receiver's freshness check on the nonce of a tag that verified
// (shared_key.h). A nonce is the sender's wall-clock send time, a sender id drawn at random once per
// process, and that process's counter. The guard refuses a datagram
//   - sent before the guard started (a server restart forgets every window, so what was captured
//     before it is refused by its time), or more than `freshness_ns` from the guard's clock: untimely;
//   - whose counter its sender has used already, or kWindow or more behind the newest counter seen
//     from that sender: replayed (a sliding window per sender, as DTLS and IPsec keep one).
// A sender is remembered until every datagram it sent has become untimely, so forgetting it lets no
// replay in; at most kCapacity at once (a new sender beyond them is refused as untimely until some
// expire). The clock is CLOCK_REALTIME, so keyed hosts' clocks must agree within freshness_ns (NTP).
// Pure: no clock of its own, no sockets; allocates only for a new sender; not thread-safe.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <unordered_map>

#include "protocols/shared_key/shared_key.h"

namespace animera {

class ReplayGuard {
 public:
  static constexpr uint64_t kWindow = 1024;  // counters per sender remembered behind its newest
  static constexpr size_t kCapacity = 4096;  // senders remembered at once
  enum class Verdict : uint8_t { kFresh, kReplayed, kUntimely };

  // `start_ns`: the guard's start on the wall clock (datagrams sent before it are refused).
  ReplayGuard(uint64_t start_ns, uint64_t freshness_ns);

  // The nonce of a datagram whose tag verified, at `now_ns` on the wall clock. A fresh one is marked seen.
  Verdict Admit(std::span<const uint8_t, SharedKey::kNonceSize> nonce, uint64_t now_ns);
  // Forgets the senders whose every datagram is untimely at `now_ns`.
  void Expire(uint64_t now_ns);
  void set_freshness(uint64_t freshness_ns) { freshness_ns_ = freshness_ns; }
  size_t senders() const { return senders_.size(); }

 private:
  struct Window {
    uint64_t newest = 0;       // the highest counter seen
    uint64_t newest_time = 0;  // the latest send time seen
    std::array<uint64_t, kWindow / 64> seen{};  // bit c % kWindow: counter c seen, for c in (newest - kWindow, newest]
  };
  bool Timely(uint64_t time_ns, uint64_t now_ns) const;

  uint64_t start_ns_;
  uint64_t freshness_ns_;
  std::unordered_map<uint64_t, Window> senders_;
};

}  // namespace animera
