// SPDX-License-Identifier: MIT
//
// The server engine without sockets (engine_harness.h): address validation, its challenges and tokens, and
// the per-host bounds on output joints and builds.
#include "engine_harness.h"

namespace animera::engine {
namespace {

using namespace harness;

// --- Address validation -----------------------------------------------------------------------------

// What the engine sent to `to` since `from_index`, in bytes.
size_t BytesSentTo(const Harness& h, const net::Endpoint& to, size_t from_index = 0) {
  size_t n = 0;
  for (size_t i = from_index; i < h.sent.size(); ++i) n += h.sent_to[i] == to ? h.sent[i].size() : 0;
  return n;
}

TEST(Engine, AnUnprovenAddressGetsOnlyAChallengeAtMostThreeTimesItsRequest) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  std::mt19937 rng(11);
  SubscriptionRequest big;
  big.stream = "mocap";
  big.request_id = 5;
  big.target = test::RandomSkeleton(rng, 1024, true, "j");
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, big);
  const std::vector<uint8_t> inline_skeleton = Bytes(b);
  native::BuildStatsRequest(b, 3);
  const std::vector<uint8_t> stats = Bytes(b);
  b.Clear();
  b.Finish(fb::CreateStatsRequest(b), fb::StatsRequestIdentifier());  // the smallest request there is
  const std::vector<uint8_t> tiny_stats = Bytes(b);
  struct Case {
    const char* name;
    std::vector<uint8_t> request;
    bool answered;  // with a Challenge
  };
  const std::vector<Case> cases = {
      {"subscribe by character", Subscribe("mocap", "humanik"), true},
      {"subscribe with a 1024-joint skeleton", inline_skeleton, true},
      {"heartbeat", Subscribe("mocap", "humanik", 1, SubscriptionAction::kHeartbeat), true},
      {"unsubscribe", Subscribe("mocap", "humanik", 1, SubscriptionAction::kUnsubscribe), false},
      {"stats request", stats, true},
      {"the smallest stats request (an empty table)", tiny_stats, true},
  };
  uint16_t port = 42000;
  for (const Case& c : cases) {
    const net::Endpoint victim = net::Endpoint::LoopbackV4(port++);
    const size_t before = h.sent.size(), unproven = h.drops(DropReason::kUnproven);
    h.RawControl(c.request, victim);
    EXPECT_EQ(h.drops(DropReason::kUnproven), unproven + 1) << c.name;
    const size_t out = BytesSentTo(h, victim, before);
    EXPECT_LE(out, 3 * c.request.size()) << c.name;
    EXPECT_EQ(h.sent.size() - before, c.answered ? 1u : 0u) << c.name;
    if (c.answered) {
      EXPECT_TRUE(test::ChallengeTokenOf(h.sent.back()).has_value()) << c.name;
      EXPECT_LE(h.sent.back().size(), 56u) << c.name << ": the size protocol/README.md gives";
    }
  }
  EXPECT_EQ(h.engine.subscriber_count(), 0u) << "nothing is subscribed before the address is proven";
  EXPECT_TRUE(h.builds.empty()) << "and nothing is built";
  const size_t before = h.sent.size();
  h.Ingress({Frame("mocap", 1, std::vector<Quat>(cmu.size(), kIdentityQuat))});
  EXPECT_EQ(h.sent.size(), before) << "no frame goes to an unproven address";
}

TEST(Engine, ATokenIsGoodOnlyForItsAddressAndPortAndForTwoPeriods) {
  ServerConfig config = DefaultServerConfig();
  config.token_period_ms = 1000;
  Harness h(config);
  h.Ingress({Announcement("mocap", Cmu())});
  const net::Endpoint a = net::Endpoint::LoopbackV4(43000), same_host = net::Endpoint::LoopbackV4(43001),
                      other_host = net::Endpoint::Parse("127.0.0.2:43000").value();
  flatbuffers::FlatBufferBuilder b;
  native::BuildStatsRequest(b, 1);
  const std::vector<uint8_t> stats = Bytes(b);
  h.RawControl(stats, a);
  ASSERT_FALSE(h.sent.empty());
  const std::vector<uint8_t> token = test::ChallengeTokenOf(h.sent.back()).value();
  EXPECT_EQ(token.size(), AddressTokens::kSize);
  const auto answer = [&](const net::Endpoint& from) {
    h.RawControl(test::WithToken(stats, token), from);
    return native::Inspect(h.sent.back()).kind;
  };
  EXPECT_EQ(answer(a), native::MessageKind::kStats);
  EXPECT_EQ(answer(same_host), native::MessageKind::kChallenge) << "another port";
  EXPECT_EQ(answer(other_host), native::MessageKind::kChallenge) << "another host";
  std::vector<uint8_t> forged = token;
  forged.back() ^= 1;
  h.RawControl(test::WithToken(stats, forged), a);
  EXPECT_EQ(native::Inspect(h.sent.back()).kind, native::MessageKind::kChallenge) << "a forged MAC";

  // The next period: still served, and a fresh token follows the answer.
  h.now += 1000 * kMs;
  const size_t before = h.sent.size();
  h.RawControl(test::WithToken(stats, token), a);
  ASSERT_EQ(h.sent.size(), before + 2);
  EXPECT_EQ(native::Inspect(h.sent[before]).kind, native::MessageKind::kStats);
  const std::vector<uint8_t> renewed = test::ChallengeTokenOf(h.sent[before + 1]).value();
  EXPECT_NE(renewed, token);
  // Two periods on, the old token is no good, the renewed one is.
  h.now += 1000 * kMs;
  EXPECT_EQ(answer(a), native::MessageKind::kChallenge);
  h.RawControl(test::WithToken(stats, renewed), a);
  EXPECT_EQ(native::Inspect(h.sent[h.sent.size() - 2]).kind, native::MessageKind::kStats);

  // A server run of its own has a key of its own: this server's tokens mean nothing there.
  Harness other(config);
  other.RawControl(test::WithToken(stats, renewed), a);
  EXPECT_EQ(native::Inspect(other.sent.back()).kind, native::MessageKind::kChallenge);
}

TEST(Engine, AProvenSubscriberIsServedAndItsHeartbeatsNeedTheToken) {
  Harness h;
  h.Ingress({Announcement("mocap", Cmu())});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  EXPECT_EQ(h.challenges_answered, 1u);
  h.RunBuilds();
  ASSERT_EQ(Acks(h).size(), 1u);
  EXPECT_EQ(Acks(h)[0].status, AckStatus::kOk);
  // A forged heartbeat (no token) does not keep the subscription alive; the client's own do.
  const std::vector<uint8_t> heartbeat = Subscribe("mocap", "humanik", 1, SubscriptionAction::kHeartbeat);
  for (int i = 0; i < 6; ++i) {
    h.now += 1000 * kMs;
    h.RawControl(heartbeat, h.client);
    h.Tick();
  }
  EXPECT_EQ(h.engine.subscriber_count(), 0u) << "expired: forged heartbeats do not count";
  // A forged Unsubscribe does not end a real subscription.
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  ASSERT_EQ(h.engine.subscriber_count(), 1u);
  h.RawControl(Subscribe("mocap", "humanik", 1, SubscriptionAction::kUnsubscribe), h.client);
  EXPECT_EQ(h.engine.subscriber_count(), 1u);
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kUnsubscribe), h.client);
  EXPECT_EQ(h.engine.subscriber_count(), 0u);
}

TEST(Engine, AFloodOfForgedSubscribesBuildsNothingAndReflectsAtMostThreeTimesIt) {
  Harness h;
  h.Ingress({Announcement("mocap", Cmu())});
  std::mt19937 rng(5);
  SubscriptionRequest r;
  r.stream = "mocap";
  r.target = test::RandomSkeleton(rng, 1024, true, "j");
  flatbuffers::FlatBufferBuilder b;
  size_t in = 0;
  const size_t before = h.sent.size();
  for (uint32_t i = 0; i < 1100; ++i) {
    r.request_id = i + 1;
    native::BuildSubscription(b, r);
    // Forged sources: 11 hosts, 100 ports each, as a spoofer on the same network could send.
    const net::Endpoint from = net::Endpoint::Parse("127.0.1." + std::to_string(1 + i % 11) + ":" + std::to_string(20000 + i)).value();
    h.RawControl(Bytes(b), from);
    in += b.GetSize();
  }
  size_t out = 0;
  for (size_t i = before; i < h.sent.size(); ++i) out += h.sent[i].size();
  EXPECT_TRUE(h.builds.empty());
  EXPECT_EQ(h.engine.subscriber_count(), 0u);
  EXPECT_EQ(h.drops(DropReason::kUnproven), 1100u);
  EXPECT_LE(out, 3 * in);
  EXPECT_LE(out, in / 100) << "challenges are small next to 1024-joint requests";
}

TEST(Engine, OutputJointsAndBuildsPerHostAreBounded) {
  ServerConfig config = DefaultServerConfig();
  config.max_output_joints = 3 * 22;  // the stream's own three humanik-sized outputs
  config.max_builds_per_host = 2;
  Harness h(config);
  h.Ingress({Announcement("mocap", Cmu())});
  const auto subscribe = [&](bool align, const std::string& preset, uint16_t port) {
    SubscriptionRequest r;
    r.stream = "mocap";
    r.character = "humanik";
    r.retarget.align_rest_pose = align;
    r.retarget.preset = preset;
    flatbuffers::FlatBufferBuilder b;
    native::BuildSubscription(b, r);
    h.Control(Bytes(b), net::Endpoint::LoopbackV4(port));
    return Acks(h).empty() ? AckInfo{} : Acks(h).back();
  };
  // Builds stay queued (not run) here: the host's third build is refused.
  subscribe(true, "", 44000);
  subscribe(false, "", 44001);
  EXPECT_EQ(h.builds.size(), 2u);
  const AckInfo third = subscribe(true, "cmu:humanik", 44002);
  EXPECT_EQ(third.status, AckStatus::kError);
  EXPECT_NE(third.message.find("max_builds_per_host"), std::string::npos) << third.message;
  EXPECT_GT(third.retry_after_ms, 0u) << "busy, not refused";
  EXPECT_EQ(h.drops(DropReason::kSubscriptionLimit), 1u);
  EXPECT_EQ(h.builds.size(), 2u);
  // Once built, the host may ask again; a shared output costs nothing more.
  h.RunBuilds();
  EXPECT_EQ(subscribe(true, "cmu:humanik", 44002).status, AckStatus::kOk);
  EXPECT_EQ(subscribe(true, "", 44003).status, AckStatus::kOk) << "shares the first output";
  EXPECT_EQ(h.engine.output_count(), 3u);
  // A fourth distinct output would pass max_output_joints.
  SubscriptionRequest r;
  r.stream = "mocap";
  r.character = "humanik";
  r.retarget.align_rest_pose = false;
  r.retarget.preset = "cmu:humanik";
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, r);
  h.Control(Bytes(b), net::Endpoint::Parse("127.0.0.9:44004").value());
  EXPECT_EQ(Acks(h).back().status, AckStatus::kError);
  EXPECT_NE(Acks(h).back().message.find("max_output_joints"), std::string::npos) << Acks(h).back().message;
  EXPECT_EQ(Acks(h).back().retry_after_ms, 0u) << "refused: asking again will not help";
  EXPECT_EQ(h.engine.output_count(), 3u);
  EXPECT_EQ(h.engine.subscriber_count(), 4u);
}

TEST(Engine, WithoutAddressValidationRequestsAreServedAtOnce) {
  ServerConfig config = DefaultServerConfig();
  config.validate_addresses = false;
  Harness h(config);
  h.Ingress({Announcement("mocap", Cmu())});
  h.RawControl(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  ASSERT_EQ(Acks(h).size(), 1u);
  EXPECT_EQ(Acks(h)[0].status, AckStatus::kOk);
  EXPECT_EQ(h.drops(DropReason::kUnproven), 0u);
}

}  // namespace
}  // namespace animera::engine
