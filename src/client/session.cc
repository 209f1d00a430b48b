// SPDX-License-Identifier: MIT
#include "client/session.h"

#include <algorithm>
#include <climits>
#include <utility>

#include "protocols/native/messages.h"

namespace animera::client {
namespace {

constexpr uint64_t kNever = UINT64_MAX;
// Challenges answered at once in a row; past that, resends keep their usual spacing.
constexpr int kImmediateChallenges = 3;

std::string Ms(uint64_t ns) { return std::to_string(ns / 1'000'000) + " ms"; }

}  // namespace

Result<SubscriptionSession> SubscriptionSession::Create(SubscriptionRequest request, std::string where,
                                                        const SessionOptions& options, uint64_t now_ns) {
  SubscriptionSession s;
  request.action = SubscriptionAction::kSubscribe;
  s.request_ = std::move(request);
  s.where_ = std::move(where);
  s.options_ = options;
  s.options_.attempts = std::max(1, options.attempts);
  s.options_.ack_timeout_ns = std::max<uint64_t>(1, options.ack_timeout_ns);
  if (Status built = s.Rebuild(); !built) return built.error();
  s.deadline_ns_ = now_ns + s.options_.ack_timeout_ns;
  s.next_subscribe_ns_ = now_ns;
  s.last_heard_ns_ = now_ns;
  if (options.heartbeat_interval_ns > 0) s.heartbeat_ns_ = options.heartbeat_interval_ns;
  return s;
}

Status SubscriptionSession::Rebuild() {
  Result<native::SubscriptionDatagrams> d = native::BuildSubscriptionDatagrams(request_, where_);
  if (!d) return d.error();
  request_.request_id = d->request_id;
  subscribe_ = std::move(d->subscribe);
  heartbeat_ = std::move(d->heartbeat);
  unsubscribe_ = std::move(d->unsubscribe);
  return Ok{};
}

SubscriptionSession::Outgoing SubscriptionSession::Next(uint64_t now_ns) {
  switch (state_) {
    case State::kFailed: return {};
    case State::kSubscribing: {
      if (!resubscribing_ && now_ns >= deadline_ns_ && !send_now_) {
        state_ = State::kFailed;
        failure_ = where_ + ": no answer within " + Ms(options_.ack_timeout_ns) + " (" + std::to_string(sends_) +
                   " attempts); is the server running, and is this its subscriber port?";
        return {};
      }
      const bool due = (resubscribing_ || sends_ < options_.attempts) && now_ns >= next_subscribe_ns_;
      if (!send_now_ && !due) return {};
      if (due) {
        ++sends_;
        const uint64_t spacing = options_.ack_timeout_ns / static_cast<uint64_t>(options_.attempts);
        next_subscribe_ns_ = std::max(next_subscribe_ns_ + spacing, now_ns + spacing / 2);
      }
      send_now_ = false;
      ++counters_.subscribes;
      return {subscribe_, Kind::kSubscribe};
    }
    case State::kPending:
    case State::kActive: {
      if (state_ == State::kActive && now_ns - std::min(now_ns, last_heard_ns_) >= options_.silence_ns) {
        Resubscribe(now_ns);
        return Next(now_ns);
      }
      if (!send_now_ && now_ns < next_heartbeat_ns_) return {};
      if (now_ns >= next_heartbeat_ns_) {
        next_heartbeat_ns_ += heartbeat_ns_;
        if (next_heartbeat_ns_ <= now_ns) next_heartbeat_ns_ = now_ns + heartbeat_ns_;  // after a stall, no burst
      }
      send_now_ = false;
      ++counters_.heartbeats;
      return {heartbeat_, Kind::kHeartbeat};
    }
  }
  return {};
}

uint64_t SubscriptionSession::next_wake_ns() const {
  if (send_now_) return 0;
  switch (state_) {
    case State::kFailed: return kNever;
    case State::kSubscribing: {
      uint64_t wake = resubscribing_ ? kNever : deadline_ns_;
      if (resubscribing_ || sends_ < options_.attempts) wake = std::min(wake, next_subscribe_ns_);
      return wake;
    }
    case State::kPending: return next_heartbeat_ns_;
    case State::kActive: {
      const uint64_t silent = last_heard_ns_ > kNever - options_.silence_ns ? kNever : last_heard_ns_ + options_.silence_ns;
      return std::min(next_heartbeat_ns_, silent);
    }
  }
  return kNever;
}

void SubscriptionSession::Resubscribe(uint64_t now_ns) {
  state_ = State::kSubscribing;
  resubscribing_ = true;
  held_ = false;
  sends_ = 0;
  next_subscribe_ns_ = now_ns;
  last_heard_ns_ = now_ns;
  ++counters_.resubscribes;
}

bool SubscriptionSession::OnAck(const AckInfo& ack, uint64_t now_ns) {
  if (ack.request_id != request_.request_id || (!ack.stream.empty() && ack.stream != request_.stream)) return false;
  last_heard_ns_ = now_ns;
  challenges_in_a_row_ = 0;
  if (state_ == State::kFailed) return true;
  ack_ = ack;
  if (ack.status == AckStatus::kError) {
    if (state_ == State::kSubscribing && ack.retry_after_ms > 0) {
      // Busy, not refused: the same Subscribe again once the server said it may succeed.
      next_subscribe_ns_ = now_ns + uint64_t{ack.retry_after_ms} * 1'000'000;
      deadline_ns_ = std::max(deadline_ns_, next_subscribe_ns_ + 1);
      sends_ = std::min(sends_, options_.attempts - 1);
      return true;
    }
    if (state_ == State::kSubscribing) {
      // The answer to our Subscribe: the server refuses it, and sending it again would not change that.
      state_ = State::kFailed;
      failure_ = where_ + ": refused by the server: " + ack.message;
      held_ = false;
    } else {
      Resubscribe(now_ns);  // the answer to a heartbeat: the server no longer knows us
    }
    return true;
  }
  if (options_.heartbeat_interval_ns == 0) {
    heartbeat_ns_ = ack.heartbeat_interval_ms > 0 ? uint64_t{ack.heartbeat_interval_ms} * 1'000'000 : 1'000'000'000;
  }
  if (state_ == State::kSubscribing) next_heartbeat_ns_ = now_ns + heartbeat_ns_;
  held_ = true;
  resubscribing_ = false;
  send_now_ = false;
  state_ = ack.status == AckStatus::kOk ? State::kActive : State::kPending;
  return true;
}

bool SubscriptionSession::OnChallenge(uint64_t request_id, std::span<const uint8_t> token, uint64_t now_ns) {
  if (request_id != request_.request_id) return false;
  last_heard_ns_ = now_ns;
  ++counters_.challenges;
  AdoptToken(token);
  if (state_ != State::kFailed && ++challenges_in_a_row_ <= kImmediateChallenges) send_now_ = true;
  return true;
}

bool SubscriptionSession::OnDatagram(std::span<const uint8_t> datagram, uint64_t now_ns) {
  OnHeard(now_ns);
  // Only an ack or a challenge is worth the verifier.
  const bool ack = datagram.size() >= 8 && fb::SubscriptionAckBufferHasIdentifier(datagram.data());
  const bool challenge = datagram.size() >= 8 && fb::ChallengeBufferHasIdentifier(datagram.data());
  if ((!ack && !challenge) || native::Inspect(datagram).drop != DropReason::kNone) return false;
  if (ack) return OnAck(native::ReadSubscriptionAck(*flatbuffers::GetRoot<fb::SubscriptionAck>(datagram.data())), now_ns);
  const fb::Challenge& c = *flatbuffers::GetRoot<fb::Challenge>(datagram.data());
  return OnChallenge(c.request_id(), native::ChallengeToken(c), now_ns);
}

void SubscriptionSession::AdoptToken(std::span<const uint8_t> token) {
  if (std::equal(token.begin(), token.end(), request_.token.begin(), request_.token.end())) return;
  request_.token.assign(token.begin(), token.end());
  // The token makes the datagrams a few bytes longer; one that fitted before fits now unless it was
  // within bytes of the limit, and then the session fails rather than send what cannot arrive.
  if (Status built = Rebuild(); !built) {
    state_ = State::kFailed;
    failure_ = built.message();
  }
}

std::span<const uint8_t> SubscriptionSession::Unsubscribe() {
  if (!held_) return {};
  held_ = false;
  return unsubscribe_;
}

}  // namespace animera::client
