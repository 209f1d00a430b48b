// SPDX-License-Identifier: MIT
//
// The server's sockets over real loopback (server_e2e_harness.h): a forged subscribe gets only a
// challenge, control traffic ends the fast path's wait, streaming on one socket still serves the others,
// and IPv6 loopback.
#include "client/sender.h"
#include "net/udp_socket.h"
#include "protocols/native/messages.h"
#include "server/server.h"
#include "server_e2e_harness.h"

namespace animera {
namespace {

using namespace server_e2e_harness;
using namespace std::chrono_literals;

// A Subscribe from an address that never answers (as a forger's victim would not): over real sockets on
// another loopback address, it gets one Challenge, no larger than three times itself, and no frame.
TEST(ServerEndToEnd, AForgedSubscribeGetsOnlyAChallenge) {
  RunningServer server;
  Result<client::Sender> sender = client::Sender::Open(server.ingress(), "mocap");
  ASSERT_TRUE(sender.ok());
  const Skeleton cmu = Builtin("cmu.bvh");
  ASSERT_TRUE(sender->Announce(cmu).ok());
  Result<net::UdpSocket> victim = net::UdpSocket::Bind(net::Endpoint::Parse("127.0.0.7:0").value());
  ASSERT_TRUE(victim.ok()) << victim.message();
  SubscriptionRequest r;
  r.stream = "mocap";
  r.character = "humanik";
  r.request_id = 9;
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, r);
  ASSERT_GE(victim->SendTo(native::Bytes(b), server.subscribers()), 0);
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(sender->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
    std::this_thread::sleep_for(5ms);
  }
  std::this_thread::sleep_for(50ms);
  net::ReceiveBatch batch(16, net::ReceiveBatch::kDefaultSlotCapacity);
  size_t received = 0, bytes = 0;
  for (int n; (n = victim->Receive(batch)) > 0;) {
    for (int i = 0; i < n; ++i) {
      ++received;
      bytes += batch[static_cast<size_t>(i)].bytes.size();
      EXPECT_EQ(native::Inspect(batch[static_cast<size_t>(i)].bytes).kind, native::MessageKind::kChallenge);
    }
  }
  EXPECT_EQ(received, 1u);
  EXPECT_LE(bytes, 3 * b.GetSize());
}

// While frames stream the server waits in the ingress socket's receive call, whose timeout the kernel
// rounds up to its tick; a request on the subscriber port ends that wait at once (the waker), rather
// than at the next frame or the timeout.
TEST(ServerEndToEnd, ControlTrafficEndsTheFastPathWait) {
  RunningServer server;
  const Skeleton cmu = Builtin("cmu.bvh");
  Result<client::Sender> sender = client::Sender::Open(server.ingress(), "mocap");
  ASSERT_TRUE(sender.ok());
  ASSERT_TRUE(sender->Announce(cmu).ok());
  Result<client::Subscriber> sub = SubscribeTo(server, "mocap", "ipi");
  ASSERT_TRUE(sub.ok()) << sub.message();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  client::TargetFrame got;
  for (int i = 0; i < 100; ++i) {  // a streak: the loop takes its fast path
    ASSERT_TRUE(sender->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
    ASSERT_TRUE(sub->WaitForFrame(sender->sequence() - 1, 2s, got)) << i;
  }
  ASSERT_GT(server.get().fast_path_entries(), 0u);
  const uint64_t wakes = server.get().fast_path_wakes();
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(sub->RequestStats().ok());
    ASSERT_TRUE(sender->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());  // still streaming
    ASSERT_TRUE(sub->WaitForFrame(sender->sequence() - 1, 2s, got));
  }
  EXPECT_GT(server.get().fast_path_wakes(), wakes) << "the stats requests woke the fast path";
  const Result<StatsInfo> stats = sub->RequestStats();
  ASSERT_TRUE(stats.ok()) << stats.message();
  for (const auto& [reason, count] : stats->drops) EXPECT_NE(reason, "empty") << "wake datagrams are not counted as anything";
}

// While frames stream on one ingress socket the server waits in that socket's receive call; control
// traffic and frames on another ingress socket must still be served promptly.
TEST(ServerEndToEnd, StreamingOnOneSocketStillServesTheOthers) {
  Result<net::UdpSocket> probe = net::UdpSocket::Bind(net::Endpoint::LoopbackV6(0));
  if (!probe.ok()) GTEST_SKIP() << "no IPv6 loopback on this machine: " << probe.message();
  RunningServer server(server::DefaultServerConfig(), {"127.0.0.1:0", "[::1]:0"});
  const Skeleton cmu = Builtin("cmu.bvh");
  Result<client::Sender> v4 = client::Sender::Open(server.ingress(0), "four");
  Result<client::Sender> v6 = client::Sender::Open(server.ingress(1), "six");
  ASSERT_TRUE(v4.ok() && v6.ok());
  ASSERT_TRUE(v4->Announce(cmu).ok());
  ASSERT_TRUE(v6->Announce(cmu).ok());
  SubscriptionRequest request;
  request.character = "ipi";
  request.stream = "four";
  Result<client::Subscriber> four = client::Subscriber::Subscribe(server.subscribers(), request);
  request.stream = "six";
  Result<client::Subscriber> six = client::Subscriber::Subscribe(server.subscribers(), request);
  ASSERT_TRUE(four.ok() && six.ok());
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  client::TargetFrame got;
  for (int i = 0; i < 200; ++i) {  // long enough a streak to put the server on its fast path
    ASSERT_TRUE(v4->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
    ASSERT_TRUE(four->WaitForFrame(v4->sequence() - 1, 2s, got)) << i;
  }
  EXPECT_GT(server.get().fast_path_entries(), 0u) << "the streak should have put the loop on its fast path";
  // Control traffic is answered while frames flow on the other socket.
  const uint64_t asked = net::MonotonicNowNs();
  const Result<StatsInfo> stats = four->RequestStats();
  ASSERT_TRUE(stats.ok()) << stats.message();
  EXPECT_LT(net::MonotonicNowNs() - asked, 500'000'000u);
  // A frame on the IPv6 socket gets through, and so do v4 frames after it.
  const uint64_t sent = net::MonotonicNowNs();
  ASSERT_TRUE(v6->SendFrame(pose, Vec3(0), sent).ok());
  ASSERT_TRUE(six->WaitForFrame(0, 2s, got));
  EXPECT_LT(got.client_receive_time_ns - sent, 50'000'000u) << "the other ingress socket waited too long";
  ASSERT_TRUE(v4->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
  EXPECT_TRUE(four->WaitForFrame(v4->sequence() - 1, 2s, got));
}

TEST(ServerEndToEnd, WorksOverIpv6Loopback) {
  Result<net::UdpSocket> probe = net::UdpSocket::Bind(net::Endpoint::LoopbackV6(0));
  if (!probe.ok()) GTEST_SKIP() << "no IPv6 loopback on this machine: " << probe.message();
  RunningServer server(server::DefaultServerConfig(), {"[::1]:0"}, {"[::1]:0"});
  const Skeleton cmu = Builtin("cmu.bvh");
  Result<client::Sender> sender = client::Sender::Open(server.ingress(), "six");
  ASSERT_TRUE(sender.ok());
  ASSERT_TRUE(sender->Announce(cmu).ok());
  SubscriptionRequest request;
  request.stream = "six";
  request.character = "ipi";
  Result<client::Subscriber> sub = client::Subscriber::Subscribe(server.subscribers(), request);
  ASSERT_TRUE(sub.ok()) << sub.message();
  EXPECT_TRUE(sub->local_endpoint().is_v6());
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  ASSERT_TRUE(sender->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
  client::TargetFrame got;
  EXPECT_TRUE(sub->WaitForFrame(0, 2s, got));
  EXPECT_EQ(got.rotations.size(), 22u);
}

}  // namespace
}  // namespace animera
