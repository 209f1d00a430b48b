// SPDX-License-Identifier: MIT
//
// The whole path over real loopback sockets on ephemeral ports (server_e2e_harness.h): a sender streaming
// a real capture, the server on its event loop in a thread, two subscribers with different target
// skeletons, each receiving frames equal to the offline retarget of the same input; a lossy link, a
// pending subscription, timecodes, a server restart, an unknown rig and garbage on the wire.
// (server_e2e_destinations_test.cc sends to destinations, server_e2e_sockets_test.cc checks the
// server's sockets.)
#include <time.h>

#include <optional>
#include <thread>

#include "client/sender.h"
#include "client/transport.h"
#include "io/bvh.h"
#include "kernel/retarget_job.h"
#include "net/udp_socket.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "server/server.h"
#include "server_e2e_harness.h"

namespace animera {
namespace {

using namespace server_e2e_harness;
using namespace std::chrono_literals;

// Frames are compared to RetargetJob on a rig built here from the same skeletons and map.
struct Expected {
  Retarget rig;
  std::vector<Quat> Frame(const Motion& m, size_t f, Vec3* root) const {
    std::vector<Quat> out(rig.table.target_joint_count);
    RetargetJob{&rig.table, m.Frame(f), m.root_positions[f], out, root}.Run();
    return out;
  }
};

TEST(ServerEndToEnd, TwoSubscribersWithDifferentSkeletonsReceiveTheOfflineRetarget) {
  RunningServer server;
  Result<BvhFile> capture = LoadBvh(test::Capture("01_01.bvh"));
  ASSERT_TRUE(capture.ok());
  Result<client::Sender> sender = client::Sender::Open(server.ingress(), "mocap");
  ASSERT_TRUE(sender.ok()) << sender.message();
  ASSERT_TRUE(sender->Announce(capture->skeleton).ok());

  // One by rig name, one with its own skeleton inline (the Boxing_Toes character).
  Result<BvhFile> boxing = LoadBvh(test::Capture("Boxing_Toes.bvh"));
  ASSERT_TRUE(boxing.ok());
  Result<client::Subscriber> a = SubscribeTo(server, "mocap", "humanik");
  ASSERT_TRUE(a.ok()) << a.message();
  Result<client::Subscriber> b = SubscribeTo(server, "mocap", "", boxing->skeleton);
  ASSERT_TRUE(b.ok()) << b.message();
  EXPECT_EQ(a->ack().target_joints.size(), 22u);
  EXPECT_EQ(b->ack().target_joints.size(), 21u);
  EXPECT_NE(b->ack().coverage_report.find("LowerBack * Spine"), std::string::npos);

  const Skeleton humanik = Builtin("humanik.skel");
  const Expected expect_a{BuildRetarget(capture->skeleton, humanik, AutoJointMap(capture->skeleton, humanik)).value()};
  const Expected expect_b{BuildRetarget(capture->skeleton, boxing->skeleton, AutoJointMap(capture->skeleton, boxing->skeleton)).value()};

  client::TargetFrame got;
  size_t compared = 0;
  for (size_t f = 0; f < 200; ++f) {
    ASSERT_TRUE(sender->SendFrame(capture->motion.Frame(f), capture->motion.root_positions[f], net::MonotonicNowNs()).ok());
    for (auto [subscriber, expected] : {std::pair{&*a, &expect_a}, std::pair{&*b, &expect_b}}) {
      ASSERT_TRUE(subscriber->WaitForFrame(sender->sequence() - 1, 2s, got)) << "frame " << f;
      if (got.sequence != sender->sequence()) continue;  // a newer one overtook; compare the ones we can
      Vec3 root(0.0f);
      const std::vector<Quat> want = expected->Frame(capture->motion, f, &root);
      ASSERT_EQ(got.rotations.size(), want.size());
      for (size_t j = 0; j < want.size(); ++j) ASSERT_EQ(got.rotations[j], want[j]) << "frame " << f << " joint " << j;
      EXPECT_EQ(got.root_position, root);
      EXPECT_GT(got.server_send_time_ns, 0u);
      EXPECT_LE(got.server_receive_time_ns, got.server_send_time_ns);
      EXPECT_LE(got.source_send_time_ns, got.server_receive_time_ns);
      ++compared;
    }
  }
  EXPECT_GT(compared, 390u);  // nearly every frame, for both subscribers

  const Result<StatsInfo> stats = a->RequestStats();
  ASSERT_TRUE(stats.ok()) << stats.message();
  EXPECT_EQ(stats->frames_in, 200u);
  EXPECT_EQ(stats->subscribers, 2u);
  EXPECT_GE(stats->frames_out, 398u);
  ASSERT_FALSE(stats->latency.empty());
  EXPECT_EQ(stats->latency[0].stage, "server");
  EXPECT_GT(stats->latency[0].count, 390u);
}

// A seeded lossy link between sender and server: drops become gaps, duplicates and late frames are
// dropped under their reasons, and the subscriber still ends on the newest frame.
TEST(ServerEndToEnd, LossyLinkIsCountedAndTheNewestFrameWins) {
  server::ServerConfig config = server::DefaultServerConfig();
  config.stream_timeout_ms = 50;
  RunningServer server(std::move(config));
  const Skeleton cmu = Builtin("cmu.bvh");
  Result<client::Sender> sender = client::Sender::Open(server.ingress(), "mocap");
  ASSERT_TRUE(sender.ok());
  ASSERT_TRUE(sender->Announce(cmu).ok());
  Result<client::Subscriber> sub = SubscribeTo(server, "mocap", "ipi");
  ASSERT_TRUE(sub.ok()) << sub.message();

  Result<std::unique_ptr<client::UdpTransport>> udp = client::UdpTransport::Open(server.ingress());
  ASSERT_TRUE(udp.ok());
  auto lossy = std::make_unique<client::LossyTransport>(std::move(*udp), 2026, 0.1, 0.1, 0.1);
  client::LossyTransport* link = lossy.get();
  sender->SetTransport(std::move(lossy));
  // The link's socket is another port than the one that announced: it takes the stream once that one
  // has been silent for the stream's timeout.
  std::this_thread::sleep_for(100ms);
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  for (int i = 0; i < 1000; ++i) {
    ASSERT_TRUE(sender->SendFrame(pose, Vec3(0, 17, 0), net::MonotonicNowNs()).ok());
    if (i % 50 == 0) std::this_thread::sleep_for(1ms);  // let the server keep up on a loaded machine
  }
  ASSERT_TRUE(link->Flush().ok());
  client::TargetFrame got;
  // The last frame may itself have been dropped by the link; the newest delivered is at most 1000.
  ASSERT_TRUE(sub->WaitForFrame(0, 2s, got));
  std::this_thread::sleep_for(100ms);
  ASSERT_TRUE(sub->Latest(got));

  const Result<StatsInfo> stats = sub->RequestStats();
  ASSERT_TRUE(stats.ok()) << stats.message();
  auto drops = [&](const std::string& reason) -> uint64_t {
    for (const auto& [name, count] : stats->drops) {
      if (name == reason) return count;
    }
    return 0;
  };
  const client::LossyTransport::Counts c = link->counts();
  ASSERT_EQ(stats->streams.size(), 1u);
  EXPECT_GT(c.dropped, 50u);
  EXPECT_GT(c.duplicated, 50u);
  EXPECT_GT(c.reordered, 50u);
  // Every duplicate the link made is dropped as a duplicate (or, arriving behind a newer frame, stale).
  EXPECT_GE(drops("duplicate") + drops("stale"), c.duplicated);
  EXPECT_GT(drops("stale"), 0u);  // reordered frames arrive behind their successor
  EXPECT_GT(stats->streams[0].gaps, 0u);
  // Every frame the link delivered is accepted, or dropped as a duplicate or as stale (loopback loses
  // nothing itself); superseded frames were accepted and then replaced by a newer one of their batch.
  EXPECT_EQ(stats->frames_in + drops("duplicate") + drops("stale"), c.forwarded);
  EXPECT_LE(drops("superseded"), stats->frames_in);
  EXPECT_GT(got.sequence, 900u);
}

TEST(ServerEndToEnd, PendingSubscriptionCompletesWhenTheSourceAnnounces) {
  RunningServer server;
  std::optional<Result<client::Subscriber>> sub;
  std::thread subscribing([&] {
    SubscriptionRequest request;
    request.stream = "late";
    request.character = "humanik";
    client::SubscriberOptions options;
    options.ack_timeout = 3s;
    sub.emplace(client::Subscriber::Subscribe(server.subscribers(), request, options));
  });
  std::this_thread::sleep_for(200ms);
  Result<client::Sender> sender = client::Sender::Open(server.ingress(), "late");
  ASSERT_TRUE(sender.ok());
  ASSERT_TRUE(sender->Announce(Builtin("cmu.bvh")).ok());
  subscribing.join();
  ASSERT_TRUE(sub->ok()) << sub->message();
  EXPECT_EQ((*sub)->ack().status, AckStatus::kOk);
}

// With `timecode 25`: a Sender's timecode reaches the subscriber as the source's, through the real
// server; a frame without one is labelled with its arrival on the server's wall clock, at the same rate.
TEST(ServerEndToEnd, ASendersTimecodeReachesTheSubscriber) {
  server::ServerConfig config = server::DefaultServerConfig();
  config.timecode = timing::ParseTimecodeRate("25", false).value();
  RunningServer server(config);
  Result<client::Sender> sender = client::Sender::Open(server.ingress(), "labelled");
  ASSERT_TRUE(sender.ok()) << sender.message();
  const Skeleton cmu = Builtin("cmu.bvh");
  ASSERT_TRUE(sender->Announce(cmu).ok());
  SubscriptionRequest request;
  request.stream = "labelled";
  request.character = "humanik";
  Result<client::Subscriber> sub = client::Subscriber::Subscribe(server.subscribers(), request);
  ASSERT_TRUE(sub.ok()) << sub.message();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  client::TargetFrame frame;
  ASSERT_TRUE(sender->SendFrame(pose, Vec3(0.0f), net::MonotonicNowNs(), timing::Timecode{10, 20, 30, 5, {}}).ok());
  ASSERT_TRUE(sub->WaitForFrame(0, 2s, frame));
  ASSERT_TRUE(frame.timecode.has_value());
  EXPECT_EQ(*frame.timecode, (timing::Timecode{10, 20, 30, 5, {25, 1}}));
  ASSERT_TRUE(sender->SendFrame(pose, Vec3(0.0f), net::MonotonicNowNs()).ok());
  ASSERT_TRUE(sub->WaitForFrame(frame.sequence, 2s, frame));
  ASSERT_TRUE(frame.timecode.has_value());
  EXPECT_EQ(frame.timecode->rate, (timing::TimecodeRate{25, 1, false}));
  // Within a second of the wall clock's time of day now (its frame count at 25, midnight aside).
  timespec wall{};
  clock_gettime(CLOCK_REALTIME, &wall);
  const uint64_t now_ns = static_cast<uint64_t>(wall.tv_sec) * 1'000'000'000 + static_cast<uint64_t>(wall.tv_nsec);
  const int64_t now_frames = static_cast<int64_t>(now_ns % timing::kDayNs / 40'000'000);
  EXPECT_LE(std::abs(static_cast<int64_t>(timing::ToFrameCount(*frame.timecode)) - now_frames), 25) << timing::FormatTimecode(*frame.timecode);
}

// The server restarts on the same ports: the subscriber's token and subscription mean nothing to the
// new one, and the subscriber subscribes again by itself (client/session.h), so frames flow again.
TEST(ServerEndToEnd, ASubscriberSubscribesAgainAfterTheServerRestarts) {
  server::ServerConfig config = server::DefaultServerConfig();
  config.heartbeat_interval_ms = 50;
  std::optional<RunningServer> server(std::in_place, config);
  const std::string ingress = server->ingress().ToString(), subscribers = server->subscribers().ToString();
  const Skeleton cmu = Builtin("cmu.bvh");
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  // One source streaming through the restart, from one socket.
  Result<client::Sender> sender = client::Sender::Open(server->ingress(), "mocap");
  ASSERT_TRUE(sender.ok()) << sender.message();
  const auto stream_for = [&](std::chrono::milliseconds how_long) {
    ASSERT_TRUE(sender->Announce(cmu).ok());
    for (auto until = std::chrono::steady_clock::now() + how_long; std::chrono::steady_clock::now() < until;) {
      (void)sender->SendFrame(pose, Vec3(0, 90, 0), 0);  // a refusal while the server is down is expected
      std::this_thread::sleep_for(5ms);
    }
  };
  stream_for(50ms);
  Result<client::Subscriber> sub = SubscribeTo(*server, "mocap", "humanik");
  ASSERT_TRUE(sub.ok()) << sub.message();
  stream_for(100ms);
  const uint64_t before = sub->counters().frames;
  EXPECT_GT(before, 0u);

  server.reset();
  std::this_thread::sleep_for(200ms);  // heartbeats go unanswered
  server.emplace(config, std::vector<std::string>{ingress}, std::vector<std::string>{subscribers});
  stream_for(1500ms);
  EXPECT_GT(sub->counters().frames, before + 50) << "frames from the new server";
  EXPECT_EQ(sub->ack().status, AckStatus::kOk);
}

TEST(ServerEndToEnd, UnknownRigIsRefusedWithAMessageAPersonCanActOn) {
  RunningServer server;
  Result<client::Subscriber> sub = SubscribeTo(server, "mocap", "no-such-rig");
  ASSERT_FALSE(sub.ok());
  EXPECT_NE(sub.message().find("no character named 'no-such-rig'"), std::string::npos) << sub.message();
  EXPECT_NE(sub.message().find("humanik"), std::string::npos) << "the message lists the rigs there are";
}

// Bad datagrams straight onto the real sockets, between good frames: each counted, the stream flows.
TEST(ServerEndToEnd, GarbageOnTheWireIsCountedAndTheStreamKeepsFlowing) {
  RunningServer server;
  const Skeleton cmu = Builtin("cmu.bvh");
  Result<client::Sender> sender = client::Sender::Open(server.ingress(), "mocap");
  ASSERT_TRUE(sender.ok());
  ASSERT_TRUE(sender->Announce(cmu).ok());
  Result<client::Subscriber> sub = SubscribeTo(server, "mocap", "humanik");
  ASSERT_TRUE(sub.ok()) << sub.message();
  Result<net::UdpSocket> raw = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0));
  ASSERT_TRUE(raw.ok());
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  std::vector<uint8_t> junk(512);
  for (size_t i = 0; i < junk.size(); ++i) junk[i] = static_cast<uint8_t>(i * 7 + 3);
  const std::vector<uint8_t> big(70000, 1);
  client::TargetFrame got;
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(raw->SendTo(junk, server.ingress()), 0);
    ASSERT_EQ(raw->SendTo(std::span<const uint8_t>(), server.ingress()), 0);
    raw->SendTo(big, server.ingress());  // may be refused locally (EMSGSIZE): fine either way
    ASSERT_EQ(raw->SendTo(junk, server.subscribers()), 0);
    ASSERT_TRUE(sender->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
    ASSERT_TRUE(sub->WaitForFrame(sender->sequence() - 1, 2s, got)) << i;
  }
  const Result<StatsInfo> stats = sub->RequestStats();
  ASSERT_TRUE(stats.ok());
  uint64_t empty = 0, identifier = 0;
  for (const auto& [name, count] : stats->drops) {
    if (name == "empty") empty = count;
    if (name == "identifier") identifier = count;
  }
  EXPECT_EQ(empty, 20u);
  EXPECT_EQ(identifier, 40u);
  EXPECT_EQ(stats->frames_in, 20u);
}

}  // namespace
}  // namespace animera
