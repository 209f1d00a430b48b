// SPDX-License-Identifier: MIT
// The client's transports: the seeded lossy link, the UDP link, and a Sender streaming over them to a
// bare loopback socket.
#include "client/transport.h"

#include <poll.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <cerrno>

#include "allocation_counter.h"
#include "client/sender.h"
#include "net/udp_socket.h"
#include "rig/skeleton.h"
#include "protocols/native/messages.h"

namespace animera::client {
namespace {

::testing::AssertionResult Mentions(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << part << "\"";
}

// Records what reaches it; fails every send once `fail` is set.
struct Log {
  std::vector<std::vector<uint8_t>> datagrams;
  bool fail = false;
};

class RecordingTransport final : public Transport {
 public:
  explicit RecordingTransport(Log* log) : log_(log) {}
  SendStatus Send(std::span<const uint8_t> datagram) override {
    if (log_->fail) return SendStatus::Rejected();
    log_->datagrams.emplace_back(datagram.begin(), datagram.end());
    return SendStatus();
  }

 private:
  Log* log_;
};

std::unique_ptr<LossyTransport> Lossy(Log* log, uint64_t seed, double drop, double reorder, double duplicate) {
  return std::make_unique<LossyTransport>(std::make_unique<RecordingTransport>(log), seed, drop, reorder, duplicate);
}

// Datagram i: its index in the first four bytes, then a few bytes more so sizes differ.
std::vector<uint8_t> Numbered(uint32_t i) {
  std::vector<uint8_t> d(4 + i % 13, static_cast<uint8_t>(i));
  std::memcpy(d.data(), &i, sizeof i);
  return d;
}

uint32_t Number(const std::vector<uint8_t>& d) {
  uint32_t i = 0;
  std::memcpy(&i, d.data(), sizeof i);
  return i;
}

void SendNumbered(LossyTransport& link, uint32_t count) {
  for (uint32_t i = 0; i < count; ++i) ASSERT_TRUE(link.Send(Numbered(i)).ok());
}

std::vector<uint32_t> Numbers(const Log& log) {
  std::vector<uint32_t> out;
  for (const auto& d : log.datagrams) out.push_back(Number(d));
  return out;
}

TEST(LossyTransport, SameSeedGivesSameDecisions) {
  Log a, b, c;
  {
    auto la = Lossy(&a, 7, 0.2, 0.2, 0.2), lb = Lossy(&b, 7, 0.2, 0.2, 0.2), lc = Lossy(&c, 8, 0.2, 0.2, 0.2);
    SendNumbered(*la, 500);
    SendNumbered(*lb, 500);
    SendNumbered(*lc, 500);
  }
  EXPECT_EQ(a.datagrams, b.datagrams);
  EXPECT_NE(a.datagrams, c.datagrams);
}

TEST(LossyTransport, RatesFollowTheProbabilities) {
  constexpr uint32_t kCount = 10000;
  constexpr double kDrop = 0.1, kReorder = 0.1, kDuplicate = 0.05;
  Log log;
  auto link = Lossy(&log, 12345, kDrop, kReorder, kDuplicate);
  SendNumbered(*link, kCount);
  ASSERT_TRUE(link->Flush().ok());
  const LossyTransport::Counts& n = link->counts();
  EXPECT_EQ(n.offered, kCount);
  const double kept = static_cast<double>(kCount - n.dropped);
  // Within five standard deviations of the binomial mean: a failure here is a bug, not bad luck.
  const auto near = [](double observed, double trials, double p) {
    const double sigma = std::sqrt(trials * p * (1 - p));
    return std::abs(observed - trials * p) <= 5 * sigma;
  };
  EXPECT_TRUE(near(static_cast<double>(n.dropped), kCount, kDrop)) << n.dropped;
  EXPECT_TRUE(near(static_cast<double>(n.duplicated), kept, kDuplicate)) << n.duplicated;
  // Only one datagram is held at a time, so the held share is p / (1 + p) of those kept.
  EXPECT_TRUE(near(static_cast<double>(n.reordered), kept, kReorder / (1 + kReorder))) << n.reordered;
  EXPECT_EQ(n.forwarded, kCount - n.dropped + n.duplicated);
  EXPECT_EQ(log.datagrams.size(), n.forwarded);
}

TEST(LossyTransport, ReorderSwapsNeighbours) {
  {
    // Always reorder: every pair swaps.
    Log log;
    auto link = Lossy(&log, 1, 0.0, 1.0, 0.0);
    SendNumbered(*link, 6);
    EXPECT_EQ(Numbers(log), (std::vector<uint32_t>{1, 0, 3, 2, 5, 4}));
    EXPECT_EQ(link->counts().reordered, 3u);
  }
  // Sometimes: the output is the input with some disjoint neighbour pairs swapped, nothing else.
  Log log;
  {
    auto link = Lossy(&log, 99, 0.0, 0.3, 0.0);
    SendNumbered(*link, 1000);
    const std::vector<uint32_t> out = Numbers(log);
    ASSERT_EQ(out.size(), 1000u - (link->holding() ? 1 : 0));
    uint64_t swaps = 0;
    for (size_t i = 0; i < out.size();) {
      if (out[i] == i) {
        ++i;
      } else {
        ASSERT_EQ(out[i], i + 1) << "at " << i;
        ASSERT_EQ(out[i + 1], i) << "at " << i;
        ++swaps;
        i += 2;
      }
    }
    EXPECT_EQ(swaps, link->counts().reordered - (link->holding() ? 1 : 0));
    EXPECT_GT(swaps, 100u);
  }
  EXPECT_EQ(log.datagrams.size(), 1000u);  // the destructor sent the last held one
}

TEST(LossyTransport, DuplicatesAreByteIdentical) {
  Log log;
  auto link = Lossy(&log, 3, 0.0, 0.0, 1.0);
  SendNumbered(*link, 20);
  ASSERT_EQ(log.datagrams.size(), 40u);
  for (uint32_t i = 0; i < 20; ++i) {
    EXPECT_EQ(log.datagrams[2 * i], Numbered(i));
    EXPECT_EQ(log.datagrams[2 * i + 1], Numbered(i));
  }
  EXPECT_EQ(link->counts().duplicated, 20u);
}

TEST(LossyTransport, DropExtremes) {
  Log none, all;
  auto keep = Lossy(&none, 5, 0.0, 0.0, 0.0);
  auto lose = Lossy(&all, 5, 1.0, 0.0, 0.0);
  SendNumbered(*keep, 1000);
  SendNumbered(*lose, 1000);
  EXPECT_EQ(none.datagrams.size(), 1000u);
  EXPECT_EQ(Numbers(none)[999], 999u);
  EXPECT_EQ(keep->counts().dropped, 0u);
  EXPECT_TRUE(all.datagrams.empty());
  EXPECT_EQ(lose->counts().dropped, 1000u);
  EXPECT_EQ(lose->counts().forwarded, 0u);
}

TEST(LossyTransport, FlushSendsTheHeldDatagram) {
  Log log;
  auto link = Lossy(&log, 1, 0.0, 1.0, 0.0);
  ASSERT_TRUE(link->Send(Numbered(0)).ok());
  EXPECT_TRUE(link->holding());
  EXPECT_TRUE(log.datagrams.empty());
  ASSERT_TRUE(link->Flush().ok());
  EXPECT_FALSE(link->holding());
  EXPECT_EQ(Numbers(log), std::vector<uint32_t>{0});
}

TEST(LossyTransport, ReportsTheInnerError) {
  Log log;
  log.fail = true;
  auto link = Lossy(&log, 1, 0.0, 0.0, 0.0);
  const SendStatus status = link->Send(Numbered(0));
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.kind(), SendStatus::Kind::kRejected);
  EXPECT_TRUE(Mentions(status.message(), "rejected"));
}

// --- Sender over real loopback -------------------------------------------------------------------

net::UdpSocket BindOrFail(const net::Endpoint& local) {
  Result<net::UdpSocket> socket = net::UdpSocket::Bind(local);
  EXPECT_TRUE(socket.ok()) << socket.message();
  return socket.ok() ? std::move(socket).value() : net::UdpSocket();
}

std::vector<std::vector<uint8_t>> ReceiveAll(net::UdpSocket& socket, size_t count,
                                             std::chrono::milliseconds wait = std::chrono::milliseconds(1000)) {
  net::ReceiveBatch batch(8);
  std::vector<std::vector<uint8_t>> got;
  const auto deadline = std::chrono::steady_clock::now() + wait;
  while (got.size() < count && std::chrono::steady_clock::now() < deadline) {
    pollfd p{socket.fd(), POLLIN, 0};
    ::poll(&p, 1, 10);
    EXPECT_GE(socket.Receive(batch), 0);
    for (const net::ReceivedDatagram& d : batch.datagrams()) got.emplace_back(d.bytes.begin(), d.bytes.end());
  }
  return got;
}

Skeleton ThreeJoints() {
  SkeletonBuilder builder("probe");
  builder.Add("Hips", "", Vec3(0, 90, 0));
  builder.Add("Spine", "Hips", Vec3(0, 10, 0));
  builder.Add("Head", "Spine", Vec3(0, 30, 0));
  Result<Skeleton> skeleton = builder.Build("test");
  EXPECT_TRUE(skeleton.ok()) << skeleton.message();
  return skeleton.ok() ? *skeleton : Skeleton();
}

std::vector<Quat> Pose(uint64_t frame) {
  const float a = 0.01f * static_cast<float>(frame);
  return {Quat{std::sin(a), 0, 0, std::cos(a)}, Quat{0, std::sin(a), 0, std::cos(a)}, Quat{0, 0, std::sin(a), std::cos(a)}};
}

TEST(Sender, AnnouncesThenStreamsFrames) {
  net::UdpSocket server = BindOrFail(net::Endpoint::LoopbackV4(0));
  Result<Sender> sender = Sender::Open(server.LocalEndpoint(), "mocap", SenderOptions{.session = 42});
  ASSERT_TRUE(sender.ok()) << sender.message();
  EXPECT_EQ(sender->sequence(), 0u);
  const Skeleton skeleton = ThreeJoints();
  ASSERT_TRUE(sender->Announce(skeleton).ok());
  const uint64_t before = net::MonotonicNowNs();
  for (uint64_t f = 1; f <= 3; ++f) {
    const SendStatus sent = sender->SendFrame(Pose(f), Vec3(1.0f * static_cast<float>(f), 2, 3), 1000 * f);
    ASSERT_TRUE(sent.ok()) << sent.message();
    EXPECT_EQ(sender->sequence(), f);
  }
  const uint64_t after = net::MonotonicNowNs();

  const auto got = ReceiveAll(server, 4);
  ASSERT_EQ(got.size(), 4u);
  const native::Inspection first = native::Inspect(got[0]);
  ASSERT_EQ(first.drop, DropReason::kNone);
  ASSERT_EQ(first.kind, native::MessageKind::kSkeletonAnnouncement);
  const auto* announcement = flatbuffers::GetRoot<fb::SkeletonAnnouncement>(got[0].data());
  EXPECT_EQ(announcement->stream()->str(), "mocap");
  EXPECT_EQ(announcement->session(), 42u);
  Result<Skeleton> announced = native::ReadSkeleton(*announcement->skeleton(), "announcement");
  ASSERT_TRUE(announced.ok()) << announced.message();
  ASSERT_EQ(announced->size(), 3u);
  EXPECT_EQ((*announced)[2].name, "Head");

  for (uint64_t f = 1; f <= 3; ++f) {
    const std::vector<uint8_t>& d = got[f];
    const native::Inspection in = native::Inspect(d);
    ASSERT_EQ(in.drop, DropReason::kNone);
    ASSERT_EQ(in.kind, native::MessageKind::kSourceFrame);
    const auto* frame = flatbuffers::GetRoot<fb::SourceFrame>(d.data());
    EXPECT_EQ(frame->stream()->str(), "mocap");
    EXPECT_EQ(frame->sequence(), f);
    EXPECT_EQ(frame->session(), 42u);
    EXPECT_EQ(frame->capture_time_ns(), 1000 * f);
    EXPECT_GE(frame->send_time_ns(), before);
    EXPECT_LE(frame->send_time_ns(), after);
    const std::vector<Quat> pose = Pose(f);
    const std::span<const Quat> rotations = native::Rotations(*frame);
    ASSERT_EQ(rotations.size(), pose.size());
    for (size_t j = 0; j < pose.size(); ++j) EXPECT_EQ(rotations[j], pose[j]) << "frame " << f << " joint " << j;
    EXPECT_EQ(native::ToVec3(frame->root_position()), Vec3(1.0f * static_cast<float>(f), 2, 3));
  }
}

TEST(Sender, ChoosesARandomSessionWhenUnset) {
  net::UdpSocket server = BindOrFail(net::Endpoint::LoopbackV4(0));
  Result<Sender> a = Sender::Open(server.LocalEndpoint(), "a");
  Result<Sender> b = Sender::Open(server.LocalEndpoint(), "b");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NE(a->session(), b->session());
}

TEST(Sender, RejectsAFrameThatDoesNotMatchTheSkeleton) {
  net::UdpSocket server = BindOrFail(net::Endpoint::LoopbackV4(0));
  Result<Sender> sender = Sender::Open(server.LocalEndpoint(), "mocap");
  ASSERT_TRUE(sender.ok()) << sender.message();
  ASSERT_TRUE(sender->Announce(ThreeJoints()).ok());
  const std::vector<Quat> two(2);
  const SendStatus status = sender->SendFrame(two, Vec3(0.0f), 0);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.kind(), SendStatus::Kind::kJointCountMismatch);
  EXPECT_TRUE(Mentions(status.message(), "2 rotations"));
  EXPECT_TRUE(Mentions(status.message(), "3 joints"));
  EXPECT_EQ(sender->sequence(), 0u);
}

TEST(Sender, RejectsAnEmptyStreamName) {
  Result<Sender> sender = Sender::Open(net::Endpoint::LoopbackV4(47800), "");
  ASSERT_FALSE(sender.ok());
  EXPECT_TRUE(Mentions(sender.message(), "stream name is empty"));
}

TEST(Sender, StreamsThroughALossyLink) {
  net::UdpSocket server = BindOrFail(net::Endpoint::LoopbackV4(0));
  Result<Sender> sender = Sender::Open(server.LocalEndpoint(), "mocap", SenderOptions{.session = 1});
  ASSERT_TRUE(sender.ok()) << sender.message();
  Result<std::unique_ptr<UdpTransport>> udp = UdpTransport::Open(server.LocalEndpoint());
  ASSERT_TRUE(udp.ok()) << udp.message();
  sender->SetTransport(std::make_unique<LossyTransport>(std::move(*udp), 2024, 0.5, 0.0, 0.0));
  for (uint64_t f = 1; f <= 40; ++f) ASSERT_TRUE(sender->SendFrame(Pose(f), Vec3(0.0f), f).ok());
  const auto& lossy = static_cast<LossyTransport&>(sender->transport());
  const size_t kept = 40 - lossy.counts().dropped;
  ASSERT_GT(kept, 0u);
  ASSERT_LT(kept, 40u);
  const auto got = ReceiveAll(server, kept);
  ASSERT_EQ(got.size(), kept);
  uint64_t last = 0;
  for (const auto& d : got) {
    ASSERT_EQ(native::Inspect(d).kind, native::MessageKind::kSourceFrame);
    const uint64_t sequence = flatbuffers::GetRoot<fb::SourceFrame>(d.data())->sequence();
    EXPECT_GT(sequence, last);  // gaps where the link dropped, never a repeat
    last = sequence;
  }
  EXPECT_EQ(sender->sequence(), 40u);
}

TEST(Sender, AllocatesNothingPerFrameAfterTheFirst) {
  net::UdpSocket server = BindOrFail(net::Endpoint::LoopbackV4(0));
  Result<Sender> sender = Sender::Open(server.LocalEndpoint(), "mocap");
  ASSERT_TRUE(sender.ok()) << sender.message();
  const std::vector<Quat> pose = Pose(1);
  ASSERT_TRUE(sender->SendFrame(pose, Vec3(0.0f), 1).ok());
  const uint64_t before = test::Allocations();
  for (uint64_t f = 2; f <= 100; ++f) ASSERT_TRUE(sender->SendFrame(pose, Vec3(0.0f), f).ok());
  EXPECT_EQ(test::Allocations() - before, 0u);
  EXPECT_EQ(ReceiveAll(server, 100).size(), 100u);
}

// No server listening: the connected socket gets ICMP "port unreachable" back and later sends fail.
// Counting those failures must not allocate either, or a source started before its server would
// allocate every frame.
TEST(Sender, AllocatesNothingWhenNoServerListens) {
  net::Endpoint closed;
  {
    net::UdpSocket probe = BindOrFail(net::Endpoint::LoopbackV4(0));
    closed = probe.LocalEndpoint();
  }
  Result<Sender> sender = Sender::Open(closed, "mocap");
  ASSERT_TRUE(sender.ok()) << sender.message();
  const std::vector<Quat> pose = Pose(1);
  (void)sender->SendFrame(pose, Vec3(0.0f), 1);  // grows the builder
  uint64_t refused = 0;
  const uint64_t before = test::Allocations();
  for (uint64_t f = 2; f <= 200; ++f) {
    const SendStatus s = sender->SendFrame(pose, Vec3(0.0f), f);
    if (s.kind() == SendStatus::Kind::kSystem) {
      ++refused;
      EXPECT_EQ(s.error(), ECONNREFUSED);
    }
  }
  EXPECT_EQ(test::Allocations() - before, 0u);
  EXPECT_GT(refused, 0u);  // the failure path did run
}

TEST(UdpTransport, ReportsNoListenerNamingTheDestination) {
  net::Endpoint closed;
  {
    net::UdpSocket probe = BindOrFail(net::Endpoint::LoopbackV4(0));
    closed = probe.LocalEndpoint();
  }
  Result<std::unique_ptr<UdpTransport>> udp = UdpTransport::Open(closed);
  ASSERT_TRUE(udp.ok()) << udp.message();
  // The ICMP "port unreachable" for one send fails a later one on the connected socket.
  std::string error;
  const std::vector<uint8_t> payload(8, 1);
  for (int i = 0; i < 20 && error.empty(); ++i) {
    const SendStatus s = (*udp)->Send(payload);
    if (!s.ok()) error = s.message();
  }
  EXPECT_TRUE(Mentions(error, closed.ToString()));
  EXPECT_TRUE(Mentions(error, "refused"));
}

}  // namespace
}  // namespace animera::client
