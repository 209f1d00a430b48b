// SPDX-License-Identifier: MIT
//
// The server engine without sockets (engine_harness.h): repeated subscriptions, reloads, answers that fit a
// datagram, stream ownership and takeover, allowlists, and the bounds on streams, subscriptions and values.
#include "engine_harness.h"

namespace animera::engine {
namespace {

using namespace harness;

TEST(Engine, ARepeatedSubscribeKeepsItsBuildAndIsAnsweredAgain) {
  Harness h;
  h.Ingress({Announcement("mocap", Cmu())});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.Control(Subscribe("mocap", "humanik"), h.client);  // resent while building
  EXPECT_EQ(h.builds.size(), 1u);
  h.RunBuilds();
  EXPECT_EQ(Acks(h).size(), 1u) << "the build's Ok answers both";
  h.Control(Subscribe("mocap", "humanik"), h.client);  // resent after the Ok was lost
  EXPECT_TRUE(h.builds.empty()) << "nothing to rebuild";
  ASSERT_EQ(Acks(h).size(), 2u);
  EXPECT_EQ(Acks(h)[1].status, AckStatus::kOk);
  EXPECT_EQ(h.engine.output_count(), 1u);
}

TEST(Engine, ASharedOutputLastsAsLongAsItsLastRecipient) {
  ServerConfig config = DefaultServerConfig();
  const net::Endpoint destination = net::Endpoint::LoopbackV4(41100);
  config.destinations.push_back({destination, "mocap", "humanik", {}, FindOutputFormat("native").value(), {}});
  Harness h(std::move(config));
  SubscribeHumanik(h, Cmu());
  EXPECT_EQ(h.engine.output_count(), 1u) << "the destination and the subscriber share";
  EXPECT_EQ(h.engine.subscriber_count(), 2u);
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kUnsubscribe), h.client);
  EXPECT_EQ(h.engine.output_count(), 1u);
  h.sent.clear();
  std::vector<Quat> pose(Cmu().size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 1, pose)});
  EXPECT_EQ(Frames(h).size(), 1u) << "the destination still receives";
}

TEST(Engine, EveryStreamDestinationFollowsStreamsAsTheyAppear) {
  ServerConfig config = DefaultServerConfig();
  config.destinations.push_back({net::Endpoint::LoopbackV4(41200), kEveryStream, "humanik", {}, FindOutputFormat("native").value(), {}});
  Harness h(std::move(config));
  EXPECT_EQ(h.engine.output_count(), 0u);
  h.Ingress({Announcement("one", Cmu()), Announcement("two", Cmu())});
  h.RunBuilds();
  EXPECT_EQ(h.engine.output_count(), 2u);
  std::vector<Quat> pose(Cmu().size(), kIdentityQuat);
  h.Ingress({Frame("one", 1, pose), Frame("two", 1, pose)});
  const auto frames = Frames(h);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_NE(frames[0]->stream()->str(), frames[1]->stream()->str());
}


// SIGHUP rereads the configuration from disk: every character is a new object, equal to the running one.
TEST(Engine, AReloadWithAnUnchangedConfigurationRebuildsNothing) {
  auto configured = [] {
    ServerConfig config = DefaultServerConfig();
    config.destinations.push_back({net::Endpoint::LoopbackV4(41300), "mocap", "humanik", {}, FindOutputFormat("native").value(), {}});
    config.destinations.push_back({net::Endpoint::LoopbackV4(41301), kEveryStream, "humanik", {}, FindOutputFormat("native").value(), {}});
    config.stream_skeletons["mocap"] = "cmu";
    return config;
  };
  Harness h(configured());
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  ASSERT_EQ(h.engine.output_count(), 1u);
  ASSERT_EQ(h.engine.subscriber_count(), 3u);
  std::vector<Quat> pose(Cmu().size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 1, pose)});
  EXPECT_EQ(Frames(h).size(), 3u) << "one frame to each destination and the subscriber";

  h.Reconfigure(configured());
  EXPECT_TRUE(h.builds.empty()) << "an unchanged configuration rebuilds nothing";
  EXPECT_EQ(h.engine.output_count(), 1u);
  EXPECT_EQ(h.engine.subscriber_count(), 3u);
  h.sent.clear();
  h.Ingress({Frame("mocap", 2, pose)});
  EXPECT_EQ(Frames(h).size(), 3u) << "no destination lost or doubled";

  // A changed character is rebuilt, and a destination taken out of the file stops.
  ServerConfig changed = configured();
  changed.destinations.pop_back();
  const Skeleton& humanik = *changed.characters.at("humanik");
  SkeletonBuilder longer(humanik.name());
  longer.SetAxes(humanik.axes());
  for (Joint j : humanik.joints()) {
    j.offset *= 1.5f;
    longer.Add(std::move(j));
  }
  changed.characters["humanik"] = std::make_shared<const Skeleton>(longer.Build().value());
  h.Reconfigure(std::move(changed));
  EXPECT_EQ(h.builds.size(), 1u) << "the one output to the changed character";
  EXPECT_EQ(h.engine.subscriber_count(), 2u);
  h.RunBuilds();
  h.sent.clear();
  h.Ingress({Frame("mocap", 3, pose)});
  EXPECT_EQ(Frames(h).size(), 2u);
}

// `joints` joints named with 40 characters each, all children of the first: an ack lists every name.
std::shared_ptr<const Skeleton> LongNamedSkeleton(int joints) {
  SkeletonBuilder builder("long_names");
  for (int i = 0; i < joints; ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "a_joint_with_a_rather_long_name_%08d", i);
    builder.Add(name, i == 0 ? "" : "a_joint_with_a_rather_long_name_00000000", Vec3(0, 1, 0));
  }
  return std::make_shared<const Skeleton>(builder.Build().value());
}

TEST(Engine, AnAnswerTooLargeForADatagramBecomesAClearError) {
  // 2000 joints: their names alone are more than one datagram.
  ServerConfig config = DefaultServerConfig();
  config.characters["giant"] = LongNamedSkeleton(2000);
  Harness h(std::move(config));
  h.Ingress({Announcement("mocap", Cmu())});
  h.Control(Subscribe("mocap", "giant"), h.client);
  h.RunBuilds();
  const auto acks = Acks(h);
  ASSERT_EQ(acks.size(), 1u) << "an answer arrives";
  EXPECT_EQ(acks[0].status, AckStatus::kError);
  EXPECT_NE(acks[0].message.find("more than one datagram"), std::string::npos) << acks[0].message;
  for (const auto& d : h.sent) EXPECT_LE(d.size(), kMaxDatagram);
  EXPECT_EQ(h.engine.subscriber_count(), 0u);
  EXPECT_EQ(h.drops(DropReason::kBadSubscription), 1u);
}

// The shell appends a shared key's tag to every datagram it sends: answers leave room for it. 1000
// joints named with 40 characters: their ack fits one datagram, but not one with 32 000 bytes kept free.
TEST(Engine, AnswersLeaveRoomForWhatTheShellAppends) {
  const std::shared_ptr<const Skeleton> skeleton = LongNamedSkeleton(1000);
  for (const size_t trailer : {size_t{0}, size_t{32'000}}) {
    ServerConfig config = DefaultServerConfig();
    config.characters["big"] = skeleton;
    config.datagram_trailer = trailer;
    Harness h(std::move(config));
    h.Ingress({Announcement("mocap", Cmu())});
    h.Control(Subscribe("mocap", "big"), h.client);
    h.RunBuilds();
    const auto acks = Acks(h);
    ASSERT_FALSE(acks.empty()) << trailer;
    if (trailer == 0) {
      EXPECT_EQ(acks.back().status, AckStatus::kOk) << acks.back().message;
    } else {
      EXPECT_EQ(acks.back().status, AckStatus::kError);
      EXPECT_NE(acks.back().message.find("more than one datagram (33507)"), std::string::npos) << acks.back().message;
    }
    for (const auto& d : h.sent) EXPECT_LE(d.size() + trailer, kMaxDatagram) << trailer;
  }
}

net::Endpoint At(const char* text) { return net::Endpoint::Parse(text).value(); }
net::AddressRange Range(const char* text) { return net::AddressRange::Parse(text).value(); }

// Another host (127.0.0.2 here, any address on a studio network) cannot take over a live stream, by
// frames with a session of its own or by announcements; the stream's own host restarting can.
TEST(Engine, AStreamBelongsToTheHostThatAnnouncedIt) {
  Harness h;
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const net::Endpoint attacker = At("127.0.0.2:5000");
  SubscribeHumanik(h, cmu);
  h.Ingress({Frame("mocap", 1, pose)});
  h.IngressFrom({Frame("mocap", 1'000'000, pose, Vec3(0), 666)}, attacker);
  const Skeleton ipi = std::move(LoadCharacter(test::BuiltinCharacter("ipi.bvh"), SkeletonOnly()).value().skeleton);
  h.IngressFrom({Announcement("mocap", ipi, 666)}, attacker);
  EXPECT_TRUE(h.builds.empty()) << "a foreign announcement rebuilds nothing";
  EXPECT_EQ(h.drops(DropReason::kForeignSource), 2u);
  h.Ingress({Frame("mocap", 2, pose)});
  ASSERT_EQ(Frames(h).size(), 2u) << "the real source is not locked out";
  EXPECT_EQ(Frames(h)[1]->sequence(), 2u);

  // The source restarts on a new port with a new session: once its old socket has been silent for the
  // stream's timeout, the stream is the new one's.
  h.now += 1001 * kMs;
  h.IngressFrom({Frame("mocap", 1, pose, Vec3(0), 8)}, At("127.0.0.1:40999"));
  EXPECT_EQ(Frames(h).size(), 3u);
  EXPECT_EQ(h.Snapshot().streams[0].restarts, 1u);

  // Silent for its timeout, the stream may go to another host.
  h.now += 1001 * kMs;
  h.IngressFrom({Frame("mocap", 1, pose, Vec3(0), 9)}, attacker);
  EXPECT_EQ(Frames(h).size(), 4u);
  h.Ingress({Frame("mocap", 3, pose)});
  EXPECT_EQ(h.drops(DropReason::kForeignSource), 3u) << "and then it is that host's";
}

// network_in is the network's latency: a send time from a replayed recording (minutes old) or another
// host's clock is not counted in it, and the frame itself is taken as any other.
TEST(Engine, NetworkLatencyLeavesOutSendTimesOlderThanASecond) {
  Harness h;
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const auto sent_at = [&](uint64_t sequence, uint64_t send_time_ns) {
    flatbuffers::FlatBufferBuilder b;
    native::BuildSourceFrame(b, {"mocap", sequence, 7, 0, send_time_ns, Vec3(0)}, pose);
    return Bytes(b);
  };
  const auto network_in = [&] {
    for (const StageLatencyInfo& stage : h.Snapshot().latency) {
      if (stage.stage == "network_in") return stage;
    }
    return StageLatencyInfo{};
  };
  h.now = 600'000 * kMs;  // ten minutes of uptime
  h.Ingress({Announcement("mocap", cmu), sent_at(1, h.now - 2 * kMs)});
  EXPECT_EQ(network_in().count, 1u);
  EXPECT_EQ(network_in().max_ns / kMs, 2u);
  h.Ingress({sent_at(2, h.now - 300'000 * kMs)});  // recorded five minutes ago
  EXPECT_EQ(network_in().count, 1u) << "a replayed send time is not network latency";
  EXPECT_EQ(network_in().max_ns / kMs, 2u);
  EXPECT_EQ(h.Snapshot().streams[0].frames, 2u) << "and the frame is taken";
}

// Without a key, anyone may forge the owner's address. One frame from that address on another port,
// with a session of its own, is not the owner: it takes nothing over, and the owner's next frame goes out.
TEST(Engine, AnotherPortOfTheOwnersAddressIsNotTheOwner) {
  Harness h;
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  SubscribeHumanik(h, cmu);
  h.Ingress({Frame("mocap", 1, pose)});
  ASSERT_EQ(Frames(h).size(), 1u);
  const net::Endpoint forged = h.source.WithPort(h.source.port() + 1);
  h.IngressFrom({Frame("mocap", 1, pose, Vec3(0), 666)}, forged);
  h.IngressFrom({Announcement("mocap", cmu, 666)}, forged);
  EXPECT_EQ(h.drops(DropReason::kForeignSource), 2u);
  EXPECT_EQ(h.Snapshot().streams[0].restarts, 0u);
  h.Ingress({Frame("mocap", 2, pose)});
  ASSERT_EQ(Frames(h).size(), 2u) << "the real source is not locked out";
  EXPECT_EQ(Frames(h)[1]->sequence(), 2u);
  EXPECT_EQ(h.drops(DropReason::kStale), 0u);
}

TEST(Engine, ATakeoverHostMayTakeALiveStream) {
  ServerConfig config = DefaultServerConfig();
  config.takeover = {Range("127.0.0.3")};
  Harness h(std::move(config));
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({Announcement("mocap", cmu), Frame("mocap", 1, pose)});
  h.IngressFrom({Frame("mocap", 1, pose, Vec3(0), 50)}, At("127.0.0.2:1"));
  EXPECT_EQ(h.drops(DropReason::kForeignSource), 1u);
  h.IngressFrom({Frame("mocap", 1, pose, Vec3(0), 51)}, At("127.0.0.3:1"));
  EXPECT_EQ(h.drops(DropReason::kForeignSource), 1u) << "the backup machine took it";
  EXPECT_EQ(h.Snapshot().streams[0].frames, 2u);
}

TEST(Engine, AllowlistsDropEveryoneElse) {
  ServerConfig config = DefaultServerConfig();
  config.allow_sources = {Range("10.0.0.0/8"), Range("127.0.0.1")};
  config.allow_subscribers = {Range("192.168.7.0/24")};
  Harness h(std::move(config));
  h.IngressFrom({Announcement("other", Cmu())}, At("127.0.0.2:1"));
  h.Ingress({Announcement("mocap", Cmu())});
  EXPECT_EQ(h.Snapshot().streams.size(), 1u);
  h.Control(Subscribe("mocap", "humanik"), h.client);
  EXPECT_TRUE(h.sent.empty()) << "no answer to an address outside the list";
  EXPECT_EQ(h.drops(DropReason::kNotAllowed), 2u);
  h.Control(Subscribe("mocap", "humanik"), At("192.168.7.9:4000"));
  EXPECT_EQ(h.engine.subscriber_count(), 1u);
}

// Streams cost memory; anyone can invent names. They come only from valid announcements, up to
// max_streams, and are forgotten once nobody sends or listens.
TEST(Engine, StreamsAreBoundedAndForgotten) {
  ServerConfig config = DefaultServerConfig();
  config.max_streams = 4;
  config.stream_forget_ms = 10'000;
  config.stream_skeletons["configured"] = "cmu";  // configured: counted, never forgotten
  config.destinations.push_back({At("127.0.0.1:41400"), kEveryStream, "humanik", {}, FindOutputFormat("native").value(), {}});
  Harness h(std::move(config));
  h.Control(Subscribe("invented", "humanik"), h.client);
  EXPECT_EQ(h.Snapshot().streams.size(), 1u) << "a Subscribe creates no stream";
  ASSERT_EQ(Acks(h).size(), 1u);
  EXPECT_EQ(Acks(h)[0].status, AckStatus::kPending);
  for (int i = 0; i < 10; ++i) h.Ingress({Announcement("stream" + std::to_string(i), Cmu())});
  EXPECT_EQ(h.Snapshot().streams.size(), 4u);
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 7u);

  // The subscription that came first (kept alive by its heartbeats) gets its stream when it is announced.
  for (int i = 0; i < 10; ++i) {
    h.now += 2'000 * kMs;
    h.Control(Subscribe("invented", "", 1, SubscriptionAction::kHeartbeat), h.client);
    h.Tick();
  }
  EXPECT_EQ(h.engine.subscriber_count(), 2u) << "it, and the destination on the configured stream";
  EXPECT_EQ(h.Snapshot().streams.size(), 1u) << "only the configured stream is left";
  h.Ingress({Announcement("invented", Cmu())});
  h.RunBuilds();
  EXPECT_EQ(Acks(h).back().status, AckStatus::kOk);
  const std::vector<Quat> pose(Cmu().size(), kIdentityQuat);
  h.Ingress({Frame("invented", 1, pose)});
  EXPECT_EQ(Frames(h).size(), 2u) << "to the subscriber and the every-stream destination";
  // A stream with a subscriber is kept while the subscription lives.
  for (int i = 0; i < 8; ++i) {
    h.now += 2'000 * kMs;
    h.Control(Subscribe("invented", "", 1, SubscriptionAction::kHeartbeat), h.client);
    h.Tick();
  }
  EXPECT_EQ(h.Snapshot().streams.size(), 2u);
}

// Invented streams filling max_streams hold it only while they send: a new source takes the place of one
// silent for stream_timeout_ms, not stream_forget_ms later.
TEST(Engine, AFullStreamTableTakesANewSourceOnceAnInventedStreamIsSilent) {
  ServerConfig config = DefaultServerConfig();
  config.max_streams = 4;
  Harness h(std::move(config));
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const net::Endpoint flood = At("127.0.0.9:6000");
  for (int i = 0; i < 4; ++i) h.IngressFrom({Announcement("invented" + std::to_string(i), cmu)}, flood);
  h.now += 500 * kMs;
  h.Ingress({Announcement("studio", cmu)});
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 1u) << "while the invented streams are live, none gives way";
  h.now += 501 * kMs;
  h.Ingress({Announcement("studio", cmu)});
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 1u);
  EXPECT_EQ(h.Snapshot().streams.size(), 4u);
  h.Control(Subscribe("studio", "humanik"), h.client);
  h.RunBuilds();
  h.Ingress({Frame("studio", 1, pose)});
  EXPECT_EQ(Frames(h).size(), 1u) << "the new source flows";
}

// Streams a proven client waits for, and streams from a host in allow takeover, come before invented
// ones: they take the place of a live stream nobody subscribes to, while the streams clients subscribe
// to are kept.
TEST(Engine, AStreamAClientWaitsForComesBeforeInventedOnes) {
  ServerConfig config = DefaultServerConfig();
  config.max_streams = 4;
  config.takeover = {Range("10.0.0.2")};
  Harness h(std::move(config));
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const net::Endpoint flood = At("127.0.0.9:6000");
  h.Ingress({Announcement("studio", cmu)});
  h.Control(Subscribe("studio", "humanik"), h.client);
  h.RunBuilds();
  for (int i = 0; i < 10; ++i) h.IngressFrom({Announcement("invented" + std::to_string(i), cmu)}, flood);
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 7u);
  h.Control(Subscribe("stage", "humanik", 2), At("127.0.0.1:40010"));
  ASSERT_EQ(Acks(h).back().status, AckStatus::kPending);
  const auto flood_frames = [&](uint64_t sequence) {
    for (int i = 0; i < 3; ++i) h.IngressFrom({Frame("invented" + std::to_string(i), sequence, pose)}, flood);
  };
  flood_frames(1);  // live: an ordinary newcomer would wait
  h.Ingress({Announcement("stage", cmu)});
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 7u) << "the stream a client waits for got a place";
  h.RunBuilds();
  EXPECT_EQ(Acks(h).back().status, AckStatus::kOk);
  h.now += 10 * kMs;
  flood_frames(2);
  h.IngressFrom({Announcement("backup", cmu)}, At("10.0.0.2:7000"));
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 7u) << "so did the takeover host's";
  h.now += 10 * kMs;
  flood_frames(3);
  h.IngressFrom({Announcement("invented99", cmu)}, flood);
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 8u) << "an invented stream takes no live stream's place";
  std::set<std::string> names;
  for (const auto& s : h.Snapshot().streams) names.insert(s.name);
  EXPECT_EQ(names.count("studio"), 1u) << "the subscribed stream is kept";
  EXPECT_EQ(names.count("stage"), 1u);
  EXPECT_EQ(names.count("backup"), 1u);
  h.Ingress({Frame("studio", 1, pose)});
  h.Ingress({Frame("stage", 1, pose, Vec3(0), 8)});
  EXPECT_EQ(Frames(h).size(), 2u) << "both subscribed streams flow";
}

// With a key, keyed senders (native ones) come before unkeyed ones (a VMC or mocap listener's, which have
// no tag): a keyed stream takes the place of a live unkeyed one nobody subscribes to, and is not given up
// for another keyed newcomer while it is live.
TEST(Engine, AKeyedSendersStreamComesBeforeUnkeyedOnes) {
  ServerConfig config = DefaultServerConfig();
  config.max_streams = 2;
  Harness h(std::move(config));
  const Skeleton cmu = Cmu();
  const net::Endpoint unkeyed = At("127.0.0.9:39539");
  h.IngressFrom({Announcement("vmc:a", cmu), Announcement("vmc:b", cmu)}, unkeyed);
  h.IngressFrom({Announcement("studio", cmu)}, h.source, true);
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 0u) << "the keyed stream got a place";
  h.IngressFrom({Announcement("stage", cmu)}, At("127.0.0.1:40002"), true);
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 0u) << "in place of the other unkeyed stream";
  h.IngressFrom({Announcement("booth", cmu)}, At("127.0.0.1:40003"), true);
  h.IngressFrom({Announcement("vmc:c", cmu)}, unkeyed);
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 2u) << "no live keyed stream gives way";
  std::set<std::string> names;
  for (const auto& s : h.Snapshot().streams) names.insert(s.name);
  EXPECT_EQ(names, (std::set<std::string>{"studio", "stage"}));
}

// Limits count hosts, not ports: one machine opening many sockets is still one machine.
TEST(Engine, SubscriptionLimitsArePerHost) {
  ServerConfig config = DefaultServerConfig();
  config.max_subscriptions_per_address = 3;
  Harness h(std::move(config));
  h.Ingress({Announcement("mocap", Cmu())});
  for (uint16_t port = 50000; port < 50006; ++port) h.Control(Subscribe("mocap", "humanik"), net::Endpoint::LoopbackV4(port));
  EXPECT_EQ(h.engine.subscriber_count(), 3u);
  EXPECT_EQ(h.drops(DropReason::kSubscriptionLimit), 3u);
  h.Control(Subscribe("mocap", "humanik"), At("127.0.0.5:50000"));
  EXPECT_EQ(h.engine.subscriber_count(), 4u) << "another host has its own allowance";
}

TEST(Engine, StatsAlwaysFitsOneDatagram) {
  ServerConfig config = DefaultServerConfig();
  config.max_streams = 5000;
  Harness h(std::move(config));
  const Skeleton cmu = Cmu();
  for (int i = 0; i < 2000; ++i) {
    char suffix[16];
    std::snprintf(suffix, sizeof suffix, "%05d", i);
    h.Ingress({Announcement(std::string(200, 's') + suffix, cmu)});
  }
  h.Ingress({Announcement(std::string(kMaxStreamName + 1, 'x'), cmu)});
  EXPECT_EQ(h.drops(DropReason::kStreamName), 1u);
  h.sent.clear();
  flatbuffers::FlatBufferBuilder b;
  native::BuildStatsRequest(b, 9);
  h.Control(Bytes(b), h.client);
  ASSERT_EQ(h.sent.size(), 1u);
  EXPECT_LE(h.sent[0].size(), kMaxDatagram);
  ASSERT_EQ(native::Inspect(h.sent[0]).kind, native::MessageKind::kStats);
  const StatsInfo stats = native::ReadStats(*fb::GetStats(h.sent[0].data()));
  EXPECT_EQ(stats.request_id, 9u);
  EXPECT_EQ(stats.streams_total, 2000u);
  EXPECT_GT(stats.streams.size(), 100u);
  EXPECT_LT(stats.streams.size(), 2000u);
}

// Finite but absurd input is refused where it enters, so nothing non-finite can leave: a root position
// past kMaxCoordinate, a root scale past kMaxRootScale, a skeleton offset past kMaxCoordinate.
TEST(Engine, AbsurdValuesNeverLeaveTheServer) {
  Harness h;
  const Skeleton cmu = Cmu();
  SubscribeHumanik(h, cmu);
  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 1, pose, Vec3(3e38f, 0, 0))});
  EXPECT_EQ(h.drops(DropReason::kOutOfRange), 1u);
  h.Ingress({Frame("mocap", 2, pose, Vec3(0, -2e6f, 0))});
  EXPECT_EQ(h.drops(DropReason::kOutOfRange), 2u);
  EXPECT_TRUE(Frames(h).empty());
  h.Ingress({Frame("mocap", 3, pose, Vec3(0, 9e5f, 0))});  // far, but within range
  ASSERT_EQ(Frames(h).size(), 1u);
  const Vec3 root = native::ToVec3(Frames(h)[0]->root_position());
  EXPECT_TRUE(std::isfinite(root.x) && std::isfinite(root.y) && std::isfinite(root.z));

  // A root scale of 3e38 (finite) is refused with a reason.
  SubscriptionRequest huge;
  huge.stream = "mocap";
  huge.character = "humanik";
  huge.retarget.root_scale = 3e38;
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, huge);
  h.Control(Bytes(b), net::Endpoint::LoopbackV4(41500));
  EXPECT_EQ(Acks(h).back().status, AckStatus::kError);
  EXPECT_NE(Acks(h).back().message.find("root_scale"), std::string::npos) << Acks(h).back().message;

  // A skeleton with a joint 1e30 units from its parent does not validate.
  const Result<Skeleton> built = [&] {
    SkeletonBuilder sb("far");
    for (size_t i = 0; i < cmu.size(); ++i) {
      Joint j = cmu[i];
      if (i == 3) j.offset = Vec3(1e30f, 0, 0);
      sb.Add(std::move(j));
    }
    return sb.Build();
  }();
  ASSERT_FALSE(built.ok());
  EXPECT_NE(built.message().find("more than 1000000 units"), std::string::npos) << built.message();
}

// An action from a newer protocol is not taken for a Subscribe.
TEST(Engine, AnUnknownSubscriptionActionIsDropped) {
  Harness h;
  h.Ingress({Announcement("mocap", Cmu())});
  std::vector<uint8_t> odd = Subscribe("mocap", "humanik");
  {
    flatbuffers::FlatBufferBuilder b;
    b.Finish(fb::CreateSubscription(b, static_cast<fb::SubscriptionAction>(7), b.CreateString("mocap"), 1, b.CreateString("humanik")),
             fb::SubscriptionIdentifier());
    odd = Bytes(b);
  }
  h.Control(odd, h.client);
  EXPECT_EQ(h.drops(DropReason::kBadSubscription), 1u);
  EXPECT_EQ(h.engine.subscriber_count(), 0u);
  EXPECT_TRUE(h.builds.empty());
  EXPECT_TRUE(Acks(h).empty());
}

}  // namespace
}  // namespace animera::engine
