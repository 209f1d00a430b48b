// SPDX-License-Identifier: MIT
//
// Multicast destinations: the engine describes its groups in-band, the configuration takes a group's
// TTL and interface, and over loopback (IP_MULTICAST_LOOP on `lo`) receivers that join a group, never
// talking to the server, read every frame, late joiners included, keyed ones only when tagged.
#include <poll.h>

#include <atomic>
#include <cmath>
#include <chrono>
#include <deque>
#include <thread>

#include <gtest/gtest.h>

#include "client/sender.h"
#include "client/subscriber.h"
#include "engine/engine.h"
#include "io/formats.h"
#include "loopback.h"
#include "protocols/native/decoder.h"
#include "protocols/native/messages.h"
#include "protocols/native/output_description.h"
#include "protocols/registry/output_formats.h"
#include "server/config.h"
#include "allocation_counter.h"
#include "test_support.h"

namespace animera {
namespace {

using namespace std::chrono_literals;
constexpr uint64_t kMs = 1'000'000;

Skeleton Builtin(const std::string& name) { return std::move(LoadCharacter(name, SkeletonOnly()).value().skeleton); }

// The engine alone: builds run when asked, every datagram it sends kept with its address.
struct Harness final : engine::Transmitter {
  std::deque<std::unique_ptr<engine::RetargetBuild>> builds;
  native::Decoder ingress{native::Port::kIngress};
  engine::Engine engine;
  engine::Outbox out;
  uint64_t now = 1'000 * kMs;
  std::vector<std::pair<net::Endpoint, std::vector<uint8_t>>> sent;

  explicit Harness(server::ServerConfig config)
      : engine(std::move(config), [this](std::unique_ptr<engine::RetargetBuild> b) { builds.push_back(std::move(b)); }, now),
        out(*this, 1024) {}
  uint64_t Now() override { return now; }
  void Transmit(std::span<const engine::Outbound> datagrams, std::span<char> taken) override {
    for (size_t i = 0; i < datagrams.size(); ++i) {
      sent.emplace_back(*datagrams[i].to, std::vector<uint8_t>(datagrams[i].bytes.begin(), datagrams[i].bytes.end()));
      taken[i] = 1;
    }
  }
  void RunBuilds() {
    for (; !builds.empty(); builds.pop_front()) {
      builds.front()->Run();
      engine.CompleteBuild(std::move(builds.front()), out);
    }
  }
  void Ingress(const flatbuffers::FlatBufferBuilder& b) {
    std::vector<uint8_t> bytes(b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize());
    Datagram d{std::span<uint8_t>(bytes), net::Endpoint::LoopbackV4(40001), now, false, 0, false};
    engine.OnDatagrams({&d, 1}, ingress, now, out);
  }
  // The datagrams of `kind` sent to `to` so far.
  size_t Count(const net::Endpoint& to, native::MessageKind kind) const {
    size_t n = 0;
    for (const auto& [address, bytes] : sent) n += address == to && native::Inspect(bytes).kind == kind;
    return n;
  }
};

engine::Destination To(const std::string& address, const std::string& format = "native") {
  engine::Destination d;
  d.address = net::Endpoint::Parse(address).value();
  d.stream = "mocap";
  d.character = "humanik";
  d.format = FindOutputFormat(format).value();
  return d;
}

TEST(Multicast, AGroupIsDescribedWhenBuiltAndEveryQuarterSecondAndAUnicastAddressNever) {
  server::ServerConfig config = server::DefaultServerConfig();
  const net::Endpoint group = net::Endpoint::Parse("239.255.0.1:9000").value(), unicast = net::Endpoint::Parse("127.0.0.1:9001").value();
  config.destinations = {To("239.255.0.1:9000"), To("127.0.0.1:9001")};
  Harness h(std::move(config));
  const Skeleton cmu = Builtin("cmu"), humanik = Builtin("humanik");
  flatbuffers::FlatBufferBuilder b;
  native::BuildSkeletonAnnouncement(b, "mocap", 7, cmu);
  h.Ingress(b);
  ASSERT_EQ(h.builds.size(), 1u) << "both destinations share one output";
  h.RunBuilds();
  ASSERT_EQ(h.Count(group, native::MessageKind::kOutputDescription), 1u) << "described as soon as it is built";
  EXPECT_EQ(h.Count(unicast, native::MessageKind::kOutputDescription), 0u) << "a unicast address is never described";

  const std::vector<uint8_t>& bytes = h.sent.back().second;
  Result<native::OutputDescriptionInfo> info =
      native::ReadOutputDescription(*flatbuffers::GetRoot<fb::OutputDescription>(bytes.data()), "test");
  ASSERT_TRUE(info.ok()) << info.message();
  EXPECT_EQ(info->stream, "mocap");
  EXPECT_EQ(info->character, humanik.name());
  ASSERT_EQ(info->target.size(), humanik.size());
  for (size_t j = 0; j < humanik.size(); ++j) EXPECT_EQ(info->target[j].name, humanik[j].name) << "joint " << j;

  // Frames go once to each address, with the generation the description named.
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  native::BuildSourceFrame(b, {"mocap", 1, 7, h.now, h.now, Vec3(0)}, pose);
  h.Ingress(b);
  ASSERT_EQ(h.Count(group, native::MessageKind::kTargetFrame), 1u);
  EXPECT_EQ(h.Count(unicast, native::MessageKind::kTargetFrame), 1u);
  for (const auto& [address, sent] : h.sent) {
    if (native::Inspect(sent).kind == native::MessageKind::kTargetFrame) {
      EXPECT_EQ(flatbuffers::GetRoot<fb::TargetFrame>(sent.data())->retarget_generation(), info->retarget_generation);
    }
  }

  // Repeated every 250 ms (the engine ticks every 50), so a receiver that joins late reads frames soon.
  const uint64_t built = h.now;
  for (uint64_t t = 50; t <= 1000; t += 50) {
    h.now = built + t * kMs;
    h.engine.Tick(h.now, h.out);
  }
  EXPECT_EQ(h.Count(group, native::MessageKind::kOutputDescription), 5u) << "at 0, 250, 500, 750 and 1000 ms";
  EXPECT_EQ(h.Count(unicast, native::MessageKind::kOutputDescription), 0u);
}

// The description every 250 ms goes from the encoder's own bytes: the loop thread allocates nothing for it.
TEST(Multicast, DescribingAGroupAllocatesNothing) {
  server::ServerConfig config = server::DefaultServerConfig();
  config.destinations = {To("239.255.0.1:9000")};
  Harness h(std::move(config));
  flatbuffers::FlatBufferBuilder b;
  native::BuildSkeletonAnnouncement(b, "mocap", 7, Builtin("cmu"));
  h.Ingress(b);
  h.RunBuilds();
  ASSERT_EQ(h.sent.size(), 1u) << "described when built";
  h.sent.reserve(64);  // the harness's own record of what went, grown before counting
  const size_t sent_before = h.sent.size();
  const uint64_t built = h.now, before = test::Allocations();
  for (uint64_t t = 50; t <= 1000; t += 50) {
    h.now = built + t * kMs;
    h.engine.Tick(h.now, h.out);
  }
  const uint64_t allocations = test::Allocations() - before;
  ASSERT_EQ(h.Count(net::Endpoint::Parse("239.255.0.1:9000").value(), native::MessageKind::kOutputDescription), 5u);
  EXPECT_EQ(allocations, h.sent.size() - sent_before) << "one per datagram, the harness's copy of it; none in the engine";
}

TEST(Multicast, VmcNeedsNoDescription) {
  server::ServerConfig config = server::DefaultServerConfig();
  config.destinations = {To("239.255.0.2:39539", "vmc")};
  Harness h(std::move(config));
  flatbuffers::FlatBufferBuilder b;
  native::BuildSkeletonAnnouncement(b, "mocap", 7, Builtin("cmu"));
  h.Ingress(b);
  h.RunBuilds();
  h.now += 300 * kMs;
  h.engine.Tick(h.now, h.out);
  EXPECT_TRUE(h.sent.empty()) << "VMC names its bones in every frame";
}

TEST(Multicast, TheConfigurationTakesTtlAndInterfaceForAGroupOnly) {
  Result<server::ServerConfig> config =
      server::ParseServerConfig("destination 239.1.2.3:9000 stream s character humanik ttl 4 interface lo\n"
                                "destination [ff15::77]:9000 stream s character humanik\n", "studio.conf");
  ASSERT_TRUE(config.ok()) << config.message();
  ASSERT_EQ(config->destinations.size(), 2u);
  ASSERT_EQ(config->groups.size(), 1u) << "the line that gave settings";
  EXPECT_EQ(config->groups[0].address, config->destinations[0].address);
  EXPECT_EQ(config->groups[0].ttl, 4);
  EXPECT_EQ(config->groups[0].interface, "lo");
  EXPECT_TRUE(config->destinations[1].address.is_multicast());
  EXPECT_EQ(server::MulticastGroup{}.ttl, 1) << "one hop: the link, unless told";

  const auto error = [](const std::string& line) {
    Result<server::ServerConfig> c = server::ParseServerConfig(line + "\n", "studio.conf");
    return c.ok() ? std::string("accepted") : c.message();
  };
  EXPECT_NE(error("destination 10.0.0.2:9000 stream s character humanik ttl 4").find("studio.conf:1: destination: ttl and interface are for a multicast group"),
            std::string::npos);
  EXPECT_NE(error("destination 239.1.2.3:9000 stream s character humanik ttl 256").find("ttl must be a whole number from 0 to 255"),
            std::string::npos);
  EXPECT_NE(error("destination 239.1.2.3:9000 stream s character humanik interface nosuch0").find("no network interface named 'nosuch0'"),
            std::string::npos);

  // The command line's --destination takes the same lines.
  server::ServerConfig flags = server::DefaultServerConfig();
  ASSERT_TRUE(server::AddDestinations(flags, "239.1.2.3:9000 stream s character humanik ttl 2; 127.0.0.1:9 stream s character ipi", "--destination").ok());
  ASSERT_EQ(flags.destinations.size(), 2u);
  ASSERT_EQ(flags.groups.size(), 1u);
  EXPECT_EQ(flags.groups[0].ttl, 2);
  EXPECT_EQ(flags.destinations[1].character, "ipi");
  const Status bad = server::AddDestinations(flags, "239.1.2.3:9000 stream s character nobody", "--destination");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("--destination:1: destination: no character named 'nobody'"), std::string::npos) << bad.message();
}

// --- Over loopback -----------------------------------------------------------------------------------

// A group and a port no socket of this host holds now, so test runs side by side keep to their own.
net::Endpoint FreeGroup(const char* address) {
  const net::Endpoint group = net::Endpoint::Parse(std::string(address) + ":0").value();
  Result<net::UdpSocket> probe = net::UdpSocket::Bind(group);
  return probe ? group.WithPort(probe->LocalEndpoint().port()) : group.WithPort(47931);
}

// A group on loopback, or a reason to skip: the kernel may refuse multicast on `lo`.
std::optional<std::string> LoopbackMulticastMissing(const net::Endpoint& group) {
  Result<net::UdpSocket> probe = net::UdpSocket::Bind(net::Endpoint::AnyV4(0));
  if (!probe) return probe.message();
  if (Status joined = probe->JoinGroup(group, "lo"); !joined) return joined.message();
  return std::nullopt;
}

// A server with one multicast destination on `lo`, and a source sending CMU frames to it from a thread
// every 5 ms until stopped.
struct GroupFixture {
  net::Endpoint group;
  test::RunningServer server;
  Skeleton cmu = Builtin("cmu");
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> sent{0};
  std::thread source;

  static server::ServerConfig Config(const net::Endpoint& group, std::optional<SharedKey> key) {
    server::ServerConfig config = server::DefaultServerConfig();
    config.destinations = {To(group.ToString())};
    config.groups = {{group, 1, "lo"}};
    config.key = key;
    return config;
  }
  explicit GroupFixture(const net::Endpoint& to, std::optional<SharedKey> key = std::nullopt)
      : group(to), server(Config(to, key)) {
    client::SenderOptions options;
    options.key = key;
    source = std::thread([this, options] {
      client::Sender sender = client::Sender::Open(server.ingress(), "mocap", options).value();
      std::vector<Quat> pose(cmu.size(), kIdentityQuat);
      for (uint64_t f = 0; !stop.load(); ++f) {
        if (f % 50 == 0) (void)sender.Announce(cmu);
        const float half = 0.005f * static_cast<float>(f % 100);
        pose[1] = Quat{std::sin(half), 0, 0, std::cos(half)};
        if (sender.SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok()) sent.fetch_add(1);
        std::this_thread::sleep_for(5ms);
      }
    });
  }
  ~GroupFixture() { Stop(); }
  void Stop() {
    stop = true;
    if (source.joinable()) source.join();
  }
};

client::SubscriberOptions OnLoopback(std::optional<SharedKey> key = std::nullopt) {
  client::SubscriberOptions options;
  options.interface = "lo";
  options.key = key;
  return options;
}

TEST(Multicast, ReceiversThatJoinTheGroupEachGetEveryFrameOfOneDatagram) {
  const net::Endpoint group = FreeGroup("239.255.71.1");
  if (auto missing = LoopbackMulticastMissing(group)) GTEST_SKIP() << *missing;
  GroupFixture fixture(group);
  Result<client::Subscriber> a = client::Subscriber::Join(group, "mocap", OnLoopback());
  ASSERT_TRUE(a.ok()) << a.message();
  Result<client::Subscriber> b = client::Subscriber::Join(group, "mocap", OnLoopback());
  ASSERT_TRUE(b.ok()) << b.message();
  const Skeleton humanik = Builtin("humanik");
  EXPECT_EQ(a->ack().target_joints.size(), humanik.size());
  EXPECT_EQ(a->ack().target_joints.front(), humanik[0].name);

  client::TargetFrame first;
  ASSERT_TRUE(a->WaitForFrame(0, 2s, first));
  const uint64_t frames_before = fixture.server.get().LatestStats().frames_out;
  std::this_thread::sleep_for(600ms);
  client::TargetFrame fa, fb;
  ASSERT_TRUE(a->WaitForFrame(first.sequence + 100, 2s, fa));
  ASSERT_TRUE(b->WaitForFrame(fa.sequence - 1, 2s, fb));
  std::this_thread::sleep_for(200ms);  // a stats interval
  const uint64_t frames_out = fixture.server.get().LatestStats().frames_out - frames_before;
  const uint64_t kept_a = a->counters().frames, kept_b = b->counters().frames;
  EXPECT_GE(kept_a, 100u);
  // Each frame left once: as many sends as the source frames that reached the server, not one per receiver.
  EXPECT_LE(frames_out, fixture.sent.load());
  EXPECT_GE(kept_a + kept_b, frames_out) << "two receivers, each a copy of every datagram sent";
  EXPECT_EQ(a->counters().drops[static_cast<size_t>(DropReason::kUndescribed)], 0u) << "described before its first frame";
  // With the source stopped, both hold the same newest frame: the same sequence, the same rotations.
  fixture.Stop();
  std::this_thread::sleep_for(50ms);
  client::TargetFrame last_a, last_b;
  ASSERT_TRUE(a->Latest(last_a) && b->Latest(last_b));
  EXPECT_EQ(last_a.sequence, last_b.sequence);
  EXPECT_EQ(last_a.rotations, last_b.rotations);
  EXPECT_GT(last_a.sequence, fa.sequence);
}

TEST(Multicast, ALateJoinerReadsFramesWithinASecond) {
  const net::Endpoint group = FreeGroup("239.255.71.2");
  if (auto missing = LoopbackMulticastMissing(group)) GTEST_SKIP() << *missing;
  GroupFixture fixture(group);
  std::this_thread::sleep_for(700ms);  // the stream is live and described long before the receiver joins
  const auto joining = std::chrono::steady_clock::now();
  Result<client::Subscriber> late = client::Subscriber::Join(group, "mocap", OnLoopback());
  ASSERT_TRUE(late.ok()) << late.message();
  client::TargetFrame frame;
  ASSERT_TRUE(late->WaitForFrame(0, 2s, frame));
  const auto took = std::chrono::steady_clock::now() - joining;
  EXPECT_LT(took, 1s) << "a description comes every 250 ms";
}

TEST(Multicast, WithAKeyReceiversReadOnlyTaggedDatagrams) {
  const net::Endpoint group = FreeGroup("239.255.71.3");
  if (auto missing = LoopbackMulticastMissing(group)) GTEST_SKIP() << *missing;
  const SharedKey key = SharedKey::Generate();
  GroupFixture fixture(group, key);
  Result<client::Subscriber> keyed = client::Subscriber::Join(group, "mocap", OnLoopback(key));
  ASSERT_TRUE(keyed.ok()) << keyed.message();
  client::TargetFrame frame;
  EXPECT_TRUE(keyed->WaitForFrame(0, 2s, frame));
  EXPECT_EQ(keyed->counters().drops[static_cast<size_t>(DropReason::kUnauthenticated)], 0u);

  client::SubscriberOptions other = OnLoopback(SharedKey::Generate());
  other.ack_timeout = 500ms;
  Result<client::Subscriber> wrong = client::Subscriber::Join(group, "mocap", other);
  ASSERT_FALSE(wrong.ok()) << "another key's receiver reads nothing";
  EXPECT_NE(wrong.message().find("no description of the stream"), std::string::npos) << wrong.message();
}

TEST(Multicast, VmcBundlesReachAReceiverThatJoinsTheGroup) {
  const net::Endpoint group = FreeGroup("239.255.71.4");
  if (auto missing = LoopbackMulticastMissing(group)) GTEST_SKIP() << *missing;
  Result<net::UdpSocket> receiver = net::UdpSocket::Bind(group, {.reuse_address = true});
  ASSERT_TRUE(receiver.ok()) << receiver.message();
  ASSERT_TRUE(receiver->JoinGroup(group, "lo").ok());
  server::ServerConfig config = server::DefaultServerConfig();
  engine::Destination d = To(group.ToString(), "vmc");
  d.character = "unity";
  config.destinations = {d};
  config.groups = {{group, 1, "lo"}};
  test::RunningServer server(config);
  client::Sender sender = client::Sender::Open(server.ingress(), "mocap").value();
  const Skeleton cmu = Builtin("cmu");
  ASSERT_TRUE(sender.Announce(cmu).ok());
  std::this_thread::sleep_for(100ms);  // built
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  net::ReceiveBatch batch(16);
  size_t bundles = 0;
  for (int f = 0; f < 10; ++f) {
    ASSERT_TRUE(sender.SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
    pollfd p{receiver->fd(), POLLIN, 0};
    if (::poll(&p, 1, 500) != 1) continue;
    for (int n = receiver->Receive(batch), i = 0; i < n; ++i) {
      const std::span<const uint8_t> bytes = batch[static_cast<size_t>(i)].bytes;
      bundles += bytes.size() > 8 && std::string_view(reinterpret_cast<const char*>(bytes.data()), 7) == "#bundle";
    }
  }
  EXPECT_GE(bundles, 10u) << "VMC frames are OSC bundles, several a frame";
}

}  // namespace
}  // namespace animera
