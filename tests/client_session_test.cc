// SPDX-License-Identifier: MIT
//
// The client's subscription conversation (client/session.h) without sockets or clocks: invented times,
// and the server's answers built as the engine builds them.
#include <gtest/gtest.h>

#include "client/session.h"
#include "protocols/native/messages.h"

namespace animera::client {
namespace {

constexpr uint64_t kMs = 1'000'000;
using Kind = SubscriptionSession::Kind;
using State = SubscriptionSession::State;

SubscriptionSession Make(uint64_t now = 0, SessionOptions options = {}) {
  SubscriptionRequest r;
  r.stream = "mocap";
  r.character = "humanik";
  r.request_id = 42;
  return SubscriptionSession::Create(r, "subscription to stream 'mocap'", options, now).value();
}

AckInfo Ack(AckStatus status, uint32_t heartbeat_ms = 100, std::string message = {}) {
  AckInfo a;
  a.stream = "mocap";
  a.request_id = 42;
  a.status = status;
  a.heartbeat_interval_ms = heartbeat_ms;
  a.message = std::move(message);
  return a;
}

// What a datagram the session sent says, read back as the server reads it.
SubscriptionRequest Read(std::span<const uint8_t> bytes) {
  EXPECT_EQ(native::Inspect(bytes).kind, native::MessageKind::kSubscription);
  return native::ReadSubscription(*fb::GetSubscription(bytes.data()), "test").value();
}

const std::vector<uint8_t> kToken1 = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
const std::vector<uint8_t> kToken2 = {2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2};

TEST(Session, AnswersAChallengeAtOnceAndHeartbeatsWithTheToken) {
  SubscriptionSession s = Make();
  SubscriptionSession::Outgoing out = s.Next(0);
  ASSERT_EQ(out.kind, Kind::kSubscribe);
  EXPECT_TRUE(Read(out.bytes).token.empty());
  EXPECT_TRUE(s.Next(0).bytes.empty()) << "one Subscribe at a time";

  ASSERT_TRUE(s.OnChallenge(42, kToken1, 1 * kMs));
  EXPECT_EQ(s.next_wake_ns(), 0u) << "due at once";
  out = s.Next(1 * kMs);
  ASSERT_EQ(out.kind, Kind::kSubscribe);
  const SubscriptionRequest again = Read(out.bytes);
  EXPECT_EQ(again.token, kToken1);
  EXPECT_EQ(again.character, "humanik");
  EXPECT_EQ(again.request_id, 42u);

  ASSERT_TRUE(s.OnAck(Ack(AckStatus::kOk), 2 * kMs));
  EXPECT_EQ(s.state(), State::kActive);
  EXPECT_TRUE(s.Next(50 * kMs).bytes.empty());
  EXPECT_EQ(s.next_wake_ns(), 102 * kMs) << "the ack's 100 ms interval";
  out = s.Next(102 * kMs);
  ASSERT_EQ(out.kind, Kind::kHeartbeat);
  const SubscriptionRequest heartbeat = Read(out.bytes);
  EXPECT_EQ(heartbeat.action, SubscriptionAction::kHeartbeat);
  EXPECT_EQ(heartbeat.token, kToken1);
  EXPECT_EQ(heartbeat.stream, "mocap");
  EXPECT_EQ(s.counters().challenges, 1u);
}

TEST(Session, IgnoresAnswersToOtherRequests) {
  SubscriptionSession s = Make();
  s.Next(0);
  EXPECT_FALSE(s.OnChallenge(7, kToken1, 0));
  AckInfo other = Ack(AckStatus::kOk);
  other.request_id = 7;
  EXPECT_FALSE(s.OnAck(other, 0));
  other = Ack(AckStatus::kOk);
  other.stream = "elsewhere";
  EXPECT_FALSE(s.OnAck(other, 0));
  EXPECT_EQ(s.state(), State::kSubscribing);
  EXPECT_TRUE(s.token().empty());
}

TEST(Session, WithNoAnswerItFailsAfterItsAttempts) {
  SessionOptions options;
  options.ack_timeout_ns = 400 * kMs;
  options.attempts = 4;
  SubscriptionSession s = Make(0, options);
  int subscribes = 0;
  for (uint64_t t = 0; t < 500 * kMs && s.state() != State::kFailed; t += kMs) {
    while (s.Next(t).kind == Kind::kSubscribe) ++subscribes;
  }
  EXPECT_EQ(subscribes, 4);
  ASSERT_EQ(s.state(), State::kFailed);
  EXPECT_NE(s.failure().find("no answer within 400 ms (4 attempts)"), std::string::npos) << s.failure();
  EXPECT_TRUE(s.Unsubscribe().empty()) << "the server holds nothing";
}

TEST(Session, ARefusalEndsIt) {
  SubscriptionSession s = Make();
  s.Next(0);
  s.OnAck(Ack(AckStatus::kError, 0, "no character named 'x'"), kMs);
  ASSERT_EQ(s.state(), State::kFailed);
  EXPECT_NE(s.failure().find("refused by the server: no character named 'x'"), std::string::npos) << s.failure();
  EXPECT_TRUE(s.Next(10 * kMs).bytes.empty());
}

TEST(Session, ABusyServerIsAskedAgainWhenItSaysSo) {
  SubscriptionSession s = Make();
  s.Next(0);
  AckInfo busy = Ack(AckStatus::kError, 0, "4 retargets are already building for this host");
  busy.retry_after_ms = 100;
  s.OnAck(busy, kMs);
  EXPECT_EQ(s.state(), State::kSubscribing) << "busy is not a refusal";
  EXPECT_TRUE(s.Next(50 * kMs).bytes.empty());
  EXPECT_EQ(s.Next(101 * kMs).kind, Kind::kSubscribe);
  s.OnAck(Ack(AckStatus::kOk), 102 * kMs);
  EXPECT_EQ(s.state(), State::kActive);
}

TEST(Session, PendingHeartbeatsUntilOk) {
  SubscriptionSession s = Make();
  s.Next(0);
  s.OnAck(Ack(AckStatus::kPending), kMs);
  EXPECT_EQ(s.state(), State::kPending);
  EXPECT_EQ(s.Next(101 * kMs).kind, Kind::kHeartbeat);
  s.OnAck(Ack(AckStatus::kOk), 150 * kMs);
  EXPECT_EQ(s.state(), State::kActive);
  EXPECT_EQ(s.Next(201 * kMs).kind, Kind::kHeartbeat) << "the rhythm goes on";
}

// The server restarted: its new key makes the token invalid (a Challenge answers the heartbeat), and
// it no longer knows the subscription (an Error answers the heartbeat with the new token). The session
// subscribes again, resending until answered, with no deadline.
TEST(Session, SubscribesAgainWhenTheServerRestarts) {
  SessionOptions options;
  options.ack_timeout_ns = 400 * kMs;
  SubscriptionSession s = Make(0, options);
  s.Next(0);
  s.OnChallenge(42, kToken1, 0);
  s.Next(0);
  s.OnAck(Ack(AckStatus::kOk), kMs);
  ASSERT_EQ(s.Next(101 * kMs).kind, Kind::kHeartbeat);

  s.OnChallenge(42, kToken2, 102 * kMs);
  SubscriptionSession::Outgoing out = s.Next(102 * kMs);
  ASSERT_EQ(out.kind, Kind::kHeartbeat) << "a heartbeat with the new token, at once";
  EXPECT_EQ(Read(out.bytes).token, kToken2);
  s.OnAck(Ack(AckStatus::kError, 100, "not subscribed to stream 'mocap'; subscribe again"), 103 * kMs);
  EXPECT_EQ(s.state(), State::kSubscribing);
  EXPECT_EQ(s.counters().resubscribes, 1u);
  out = s.Next(103 * kMs);
  ASSERT_EQ(out.kind, Kind::kSubscribe);
  EXPECT_EQ(Read(out.bytes).token, kToken2);
  EXPECT_EQ(Read(out.bytes).character, "humanik");
  // Unanswered for far longer than the first timeout: it keeps trying, spaced.
  int subscribes = 1;
  for (uint64_t t = 104 * kMs; t < 5'000 * kMs; t += 10 * kMs) {
    while (s.Next(t).kind == Kind::kSubscribe) ++subscribes;
  }
  EXPECT_EQ(s.state(), State::kSubscribing);
  EXPECT_GT(subscribes, 40);
  EXPECT_LT(subscribes, 60) << "every 100 ms, not a storm";
  s.OnAck(Ack(AckStatus::kOk), 5'000 * kMs);
  EXPECT_EQ(s.state(), State::kActive);
}

TEST(Session, SilenceFromTheServerMakesItSubscribeAgain) {
  SessionOptions options;
  options.silence_ns = 1'000 * kMs;
  SubscriptionSession s = Make(0, options);
  s.Next(0);
  s.OnAck(Ack(AckStatus::kOk), kMs);
  for (uint64_t t = 0; t < 900 * kMs; t += 50 * kMs) {
    s.OnHeard(t);  // frames
    s.Next(t);
  }
  EXPECT_EQ(s.state(), State::kActive);
  Kind last = Kind::kNone;
  for (uint64_t t = 900 * kMs; t <= 1'950 * kMs && last != Kind::kSubscribe; t += 10 * kMs) last = s.Next(t).kind;
  EXPECT_EQ(last, Kind::kSubscribe) << "nothing heard for a second";
  EXPECT_EQ(s.counters().resubscribes, 1u);
}

TEST(Session, ChallengesAnsweredAtOnceAreBounded) {
  SubscriptionSession s = Make();
  s.Next(0);
  int immediate = 0;
  for (int i = 0; i < 10; ++i) {
    s.OnChallenge(42, i % 2 ? kToken1 : kToken2, kMs);
    if (s.Next(kMs).kind == Kind::kSubscribe) ++immediate;
  }
  EXPECT_EQ(immediate, 3) << "a path that never keeps the token cannot make a storm";
}

TEST(Session, UnsubscribesOnceAndOnlyWhenHeld) {
  SubscriptionSession s = Make();
  s.Next(0);
  EXPECT_TRUE(s.Unsubscribe().empty());
  s.OnChallenge(42, kToken1, 0);
  s.OnAck(Ack(AckStatus::kOk), kMs);
  const std::span<const uint8_t> bye = s.Unsubscribe();
  ASSERT_FALSE(bye.empty());
  const SubscriptionRequest r = Read(bye);
  EXPECT_EQ(r.action, SubscriptionAction::kUnsubscribe);
  EXPECT_EQ(r.token, kToken1);
  EXPECT_TRUE(s.Unsubscribe().empty());
}

TEST(Session, ReadsTheServersDatagramsAsTheyArrive) {
  SessionOptions options;
  options.silence_ns = 1'000 * kMs;
  SubscriptionSession s = Make(0, options);
  s.Next(0);
  flatbuffers::FlatBufferBuilder b;
  native::BuildChallenge(b, 7, kToken1);
  EXPECT_FALSE(s.OnDatagram(native::Bytes(b), kMs)) << "another request's challenge";
  native::BuildChallenge(b, 42, kToken1);
  ASSERT_TRUE(s.OnDatagram(native::Bytes(b), kMs));
  EXPECT_EQ(Read(s.Next(kMs).bytes).token, kToken1);

  native::BuildSubscriptionAck(b, Ack(AckStatus::kOk, /*heartbeat_ms=*/10'000));
  std::vector<uint8_t> cut(native::Bytes(b).begin(), native::Bytes(b).end());
  cut.resize(cut.size() / 2);
  EXPECT_FALSE(s.OnDatagram(cut, 2 * kMs)) << "an ack's identifier on bytes that do not verify";
  EXPECT_EQ(s.state(), State::kSubscribing);
  ASSERT_TRUE(s.OnDatagram(native::Bytes(b), 2 * kMs));
  EXPECT_EQ(s.state(), State::kActive);

  // Anything else (a frame) is not an answer, but shows the server is there.
  native::BuildSourceFrame(b, {"mocap", 1, 1, 1, 1, Vec3(0.0f)}, std::vector<Quat>(3, kIdentityQuat));
  for (uint64_t t = 500 * kMs; t <= 1'500 * kMs; t += 500 * kMs) EXPECT_FALSE(s.OnDatagram(native::Bytes(b), t));
  EXPECT_EQ(s.next_wake_ns(), 2'500 * kMs) << "silent only a second after the last frame";
}

}  // namespace
}  // namespace animera::client
