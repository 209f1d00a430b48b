// SPDX-License-Identifier: MIT
//
// One subscription's conversation with the server, without sockets or clocks: what to send when, and
// what each answer means. client::Subscriber and the recorder (tools/recorder.h) drive it from their
// loops; tests drive it with invented times and answers.
//
//   Subscribe, resent until answered ──Challenge──► the same again, carrying the server's token
//        │
//        ├─ Error: refused, the session ends (kFailed)
//        └─ Pending ──► Ok: heartbeats at the interval the ack gives
//   Pending or Ok, then:
//        - an Error (the server no longer knows the subscription: it restarted), or nothing at all from
//          the server for `silence_ns` while Ok: subscribe again, resending until answered, however long;
//        - a Challenge (a new token: renewed, or the server restarted): a heartbeat with it at once.
//
// Control traffic only: it may allocate (the datagrams are built again when the token changes).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "base/result.h"
#include "protocols/control.h"

namespace animera::client {

struct SessionOptions {
  uint64_t ack_timeout_ns = 2'000'000'000;  // the first Subscribe fails with no answer within this long,
  int attempts = 4;                         // sent this many times, evenly spread over it
  uint64_t heartbeat_interval_ns = 0;       // 0: the ack's heartbeat_interval_ms, or 1 s when it gives none
  uint64_t silence_ns = 10'000'000'000;     // Ok, and nothing from the server this long: subscribe again
};

class SubscriptionSession {
 public:
  enum class State : uint8_t { kSubscribing, kPending, kActive, kFailed };
  enum class Kind : uint8_t { kNone, kSubscribe, kHeartbeat };
  struct Outgoing {
    std::span<const uint8_t> bytes;  // valid until the next call
    Kind kind = Kind::kNone;
  };
  struct Counters {
    uint64_t subscribes = 0, heartbeats = 0, challenges = 0, resubscribes = 0;
  };

  // `request.action` is forced to Subscribe; request_id 0 is replaced by a random one. Fails when the
  // request does not fit a datagram. `where` prefixes every failure.
  static Result<SubscriptionSession> Create(SubscriptionRequest request, std::string where, const SessionOptions& options,
                                            uint64_t now_ns);

  // The next datagram to send at `now_ns` (bytes empty: none). Call until none, then wait for answers
  // until next_wake_ns().
  Outgoing Next(uint64_t now_ns);
  uint64_t next_wake_ns() const;

  // The server's answers; acks and challenges for other requests are ignored (false).
  bool OnAck(const AckInfo& ack, uint64_t now_ns);
  bool OnChallenge(uint64_t request_id, std::span<const uint8_t> token, uint64_t now_ns);
  // A datagram from the server as it arrived, for loops that read the socket themselves: it shows the
  // server is there (OnHeard), and an ack or a challenge, once verified, goes to OnAck or OnChallenge
  // (true when it was this session's). Anything else (a frame) costs a look at its identifier.
  bool OnDatagram(std::span<const uint8_t> datagram, uint64_t now_ns);
  // A token that came with the answer to another request from the same socket (a StatsRequest's).
  void AdoptToken(std::span<const uint8_t> token);
  // Anything at all arrived from the server (a frame shows the subscription is alive).
  void OnHeard(uint64_t now_ns) { last_heard_ns_ = now_ns; }

  // The Unsubscribe to send when done, once (empty when the server holds nothing for us).
  std::span<const uint8_t> Unsubscribe();

  State state() const { return state_; }
  const std::string& failure() const { return failure_; }
  const std::optional<AckInfo>& ack() const { return ack_; }  // the newest for this subscription
  std::span<const uint8_t> token() const { return request_.token; }
  uint64_t request_id() const { return request_.request_id; }
  uint64_t heartbeat_interval_ns() const { return heartbeat_ns_; }
  const Counters& counters() const { return counters_; }

 private:
  SubscriptionSession() = default;
  Status Rebuild();
  void Resubscribe(uint64_t now_ns);

  SubscriptionRequest request_;
  std::string where_;
  SessionOptions options_;
  std::vector<uint8_t> subscribe_, heartbeat_, unsubscribe_;
  State state_ = State::kSubscribing;
  std::string failure_;
  std::optional<AckInfo> ack_;
  bool resubscribing_ = false;  // after the server forgot us: no deadline, no attempt limit
  bool held_ = false;           // the server holds a subscription for us (Pending or Ok, no Error since)
  bool send_now_ = false;       // a Challenge came: answer it at once
  int sends_ = 0;               // Subscribes since the last (re)start
  int challenges_in_a_row_ = 0; // answered at once up to a bound, so a broken path cannot make a storm
  uint64_t deadline_ns_ = 0, next_subscribe_ns_ = 0, next_heartbeat_ns_ = 0, last_heard_ns_ = 0;
  uint64_t heartbeat_ns_ = 1'000'000'000;
  Counters counters_;
};

}  // namespace animera::client
