// SPDX-License-Identifier: MIT
// The Subscriber's conversation with a tiny fake server on loopback (client_subscriber_harness.h):
// acknowledgements, waiting through pending, timeouts, heartbeats, stats and unsubscribing.
// (client_subscriber_frames_test.cc reads its frames, client_subscriber_sampler_test.cc samples them.)
#include "client/subscriber.h"

#include <chrono>
#include <string>

#include <gtest/gtest.h>

#include "client_subscriber_harness.h"

namespace animera::client {
namespace {

using namespace subscriber_harness;

::testing::AssertionResult Mentions(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << part << "\"";
}

TEST(Subscriber, SubscribesAndReturnsTheAck) {
  FakeServer server;
  Result<Subscriber> s = Subscriber::Subscribe(server.endpoint(), Request(), Quick());
  ASSERT_TRUE(s.ok()) << s.message();
  const AckInfo ack = s->ack();
  EXPECT_EQ(ack.status, AckStatus::kOk);
  EXPECT_EQ(ack.message, "rig ready");
  EXPECT_EQ(ack.target_joints, (std::vector<std::string>{"Hips", "Spine", "Neck", "Head"}));
  EXPECT_EQ(s->heartbeat_interval(), milliseconds(50));
  EXPECT_NE(s->request_id(), 0u);
  EXPECT_EQ(ack.request_id, s->request_id());
  const auto request = server.request();
  ASSERT_TRUE(request.has_value());
  EXPECT_EQ(request->stream, kStream);
  EXPECT_EQ(request->character, "humanik");
  EXPECT_EQ(server.client().port(), s->local_endpoint().port());
  EXPECT_EQ(s->counters().acks, 1u);
  TargetFrame frame;
  EXPECT_FALSE(s->Latest(frame));
}

TEST(Subscriber, SendsHeartbeatsAtTheInterval) {
  FakeServer server({{milliseconds(0), AckStatus::kOk, "ok"}}, 40);
  Subscriber s = SubscribeOrDie(server);
  std::this_thread::sleep_for(milliseconds(420));
  const std::vector<Clock::time_point> beats = server.heartbeats();
  // About ten in 420 ms; scheduling on a loaded machine may delay a few.
  ASSERT_GE(beats.size(), 7u);
  EXPECT_LE(beats.size(), 11u);
  const double mean_ms = std::chrono::duration<double, std::milli>(beats.back() - beats.front()).count() /
                         static_cast<double>(beats.size() - 1);
  EXPECT_NEAR(mean_ms, 40.0, 10.0);
  EXPECT_GE(s.counters().heartbeats_sent, beats.size());
}

TEST(Subscriber, ErrorAckFailsWithTheServerMessage) {
  FakeServer server({{milliseconds(0), AckStatus::kError, "no rig named 'humanik' in the configuration"}});
  Result<Subscriber> s = Subscriber::Subscribe(server.endpoint(), Request(), Quick());
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Mentions(s.message(), "no rig named 'humanik' in the configuration"));
  EXPECT_TRUE(Mentions(s.message(), kStream));
  EXPECT_TRUE(Mentions(s.message(), server.endpoint().ToString()));
}

TEST(Subscriber, NoAnswerFailsAfterTheTimeout) {
  FakeServer server(std::vector<FakeServer::Reply>{});  // never answers
  SubscriberOptions options;
  options.ack_timeout = milliseconds(300);
  options.send_attempts = 3;
  const auto start = Clock::now();
  Result<Subscriber> s = Subscriber::Subscribe(server.endpoint(), Request(), options);
  const auto elapsed = Clock::now() - start;
  ASSERT_FALSE(s.ok());
  EXPECT_GE(elapsed, milliseconds(300));
  EXPECT_LT(elapsed, milliseconds(800));
  EXPECT_TRUE(Mentions(s.message(), "no answer within 300 ms"));
  EXPECT_TRUE(Mentions(s.message(), server.endpoint().ToString()));
  EXPECT_TRUE(Eventually([&] { return server.subscribes() == 3; }));
}

TEST(Subscriber, WaitsThroughPendingForTheOk) {
  FakeServer server({{milliseconds(0), AckStatus::kPending, "waiting for 'mocap' to announce"},
                     {milliseconds(120), AckStatus::kOk, "rig built"}},
                    30);
  Result<Subscriber> s = Subscriber::Subscribe(server.endpoint(), Request(), Quick());
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(s->ack().status, AckStatus::kOk);
  EXPECT_EQ(s->ack().message, "rig built");
  EXPECT_EQ(server.subscribes(), 1);      // no resend once the server answered
  EXPECT_GE(server.heartbeats().size(), 2u);  // the pending subscription was kept alive
}

TEST(Subscriber, StillPendingAtTheTimeoutFails) {
  FakeServer server({{milliseconds(0), AckStatus::kPending, "waiting for 'mocap' to announce"}});
  SubscriberOptions options;
  options.ack_timeout = milliseconds(200);
  Result<Subscriber> s = Subscriber::Subscribe(server.endpoint(), Request(), options);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Mentions(s.message(), "still pending after 200 ms"));
  EXPECT_TRUE(Mentions(s.message(), "waiting for 'mocap' to announce"));
  // The server held a pending subscription: it is ended.
  EXPECT_TRUE(Eventually([&] { return server.unsubscribes() == 1; }));
}

TEST(Subscriber, RequestStatsReturnsTheReply) {
  FakeServer server;
  Subscriber s = SubscribeOrDie(server);
  Result<StatsInfo> stats = s.RequestStats(milliseconds(500));
  ASSERT_TRUE(stats.ok()) << stats.message();
  EXPECT_EQ(stats->frames_in, 123u);
  ASSERT_EQ(stats->streams.size(), 1u);
  EXPECT_EQ(stats->streams[0].name, kStream);
  Result<StatsInfo> second = s.RequestStats(milliseconds(500));
  ASSERT_TRUE(second.ok()) << second.message();
  EXPECT_NE(second->request_id, stats->request_id);
  EXPECT_EQ(s.counters().stats, 2u);
}

TEST(Subscriber, DestructorUnsubscribes) {
  FakeServer server;
  {
    Subscriber s = SubscribeOrDie(server);
    EXPECT_EQ(server.unsubscribes(), 0);
  }
  EXPECT_TRUE(Eventually([&] { return server.unsubscribes() == 1; }));
}

}  // namespace
}  // namespace animera::client
