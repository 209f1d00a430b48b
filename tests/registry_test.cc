// SPDX-License-Identifier: MIT
//
// A protocol is one registry row: a test-only ingress protocol and a test-only output format, each
// written here as a protocol's folder would hold it and given to the server as a row, run through the
// real server over loopback with nothing else changed. Frames in through the test decoder reach a
// native subscriber and a destination in the test format, each equal to the offline retarget.
#include <array>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "client/subscriber.h"
#include "io/formats.h"
#include "kernel/retarget_job.h"
#include "loopback.h"
#include "net/udp_socket.h"
#include "protocols/registry/listeners.h"
#include "protocols/registry/output_formats.h"
#include "rig/retarget_builder.h"
#include "server/config.h"
#include "test_support.h"

namespace animera {
namespace {

using namespace std::chrono_literals;

// --- A test protocol in: "TPRT", a sequence number, then each joint's rotation as four floats -------

constexpr char kMagic[4] = {'T', 'P', 'R', 'T'};

class TestDecoder final : public IngressDecoder {
 public:
  explicit TestDecoder(const ListenerSettings& s) : stream_(s.stream), skeleton_(s.skeleton) {}

  void Decode(Datagram& d, IngressSink& sink) override {
    const size_t joints = skeleton_->size();
    if (d.bytes.size() != 12 + 16 * joints || std::memcmp(d.bytes.data(), kMagic, 4) != 0) return sink.OnDrop(DropReason::kMalformed);
    if (!announced_) {
      announced_ = true;
      return sink.OnSkeleton({stream_, 1, 42, &ReadSkeleton, skeleton_.get()}, d);
    }
    uint64_t sequence = 0;
    std::memcpy(&sequence, d.bytes.data() + 4, 8);
    SourcePose pose;
    pose.stream = stream_;
    pose.session = 1;
    pose.sequence = sequence;
    pose.receive_ns = d.receive_ns;
    pose.rotations = std::span<Quat>(reinterpret_cast<Quat*>(d.bytes.data() + 12), joints);
    sink.OnPose(pose, d);
  }
  std::string Summary() const override { return "test protocol: stream " + stream_ + "\n"; }

 private:
  static Result<Skeleton> ReadSkeleton(const void* context, const std::string&) { return *static_cast<const Skeleton*>(context); }

  std::string stream_;
  std::shared_ptr<const Skeleton> skeleton_;
  bool announced_ = false;
};

Result<std::unique_ptr<IngressDecoder>> MakeTestDecoder(const ListenerSettings& s) {
  return Result<std::unique_ptr<IngressDecoder>>(std::make_unique<TestDecoder>(s));
}

const ListenerKind kTestListener{"test", "test-in", "a test protocol", 47999, false, false, "stream skeleton", &MakeTestDecoder};

// --- A test format out: "TOUT", the sequence, then each target joint's rotation --------------------

class TestEncoder final : public EgressEncoder {
 public:
  explicit TestEncoder(const EncoderSetup& s) : joints_(s.table->target_joint_count) {
    bytes_.assign(12 + 16 * joints_ + 16, 0);  // room to align the rotations
    std::memcpy(bytes_.data(), "TOUT", 4);
    datagrams_.push_back(std::span<const uint8_t>(bytes_).first(12 + 16 * joints_));
  }
  size_t slots() const override { return 1; }
  std::span<Quat> Rotations(size_t) override { return {rotations_.data(), joints_}; }
  void Encode(size_t, const FrameStamps& stamps, Vec3) override {
    std::memcpy(bytes_.data() + 4, &stamps.sequence, 8);
    std::memcpy(bytes_.data() + 12, rotations_.data(), 16 * joints_);
  }
  std::span<const std::span<const uint8_t>> Datagrams(size_t) const override { return datagrams_; }

 private:
  size_t joints_;
  std::vector<uint8_t> bytes_;
  std::vector<std::span<const uint8_t>> datagrams_;
  alignas(16) std::array<Quat, kMaxJoints> rotations_{};
};

Result<std::unique_ptr<EgressEncoder>> MakeTestEncoder(const EncoderSetup& s) { return std::unique_ptr<EgressEncoder>(new TestEncoder(s)); }

const OutputFormat kTestFormat{"test", "a test format", false, &MakeTestEncoder, "", 0, ""};

std::vector<uint8_t> TestFrame(uint64_t sequence, std::span<const Quat> pose) {
  std::vector<uint8_t> d(12 + 16 * pose.size());
  std::memcpy(d.data(), kMagic, 4);
  std::memcpy(d.data() + 4, &sequence, 8);
  std::memcpy(d.data() + 12, pose.data(), 16 * pose.size());
  return d;
}

TEST(Registry, ATestOnlyProtocolAndFormatRunThroughTheServerAsRows) {
  const auto cmu = std::make_shared<const Skeleton>(LoadCharacter(test::BuiltinCharacter("cmu.bvh"), SkeletonOnly()).value().skeleton);
  server::ServerConfig config = server::DefaultServerConfig();
  config.listeners.push_back({&kTestListener, "127.0.0.1:0", {"performer", cmu, {}, {}}});
  test::DatagramCollector receiver;
  engine::Destination out;
  out.address = receiver.endpoint();
  out.stream = "performer";
  out.character = "humanik";
  out.format = &kTestFormat;
  config.destinations.push_back(out);
  test::RunningServer server(config);
  ASSERT_EQ(server.get().Bound("test").size(), 1u);
  const net::Endpoint test_in = server.get().Bound("test")[0];

  Result<net::UdpSocket> source = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), {});
  ASSERT_TRUE(source.ok()) << source.message();
  std::vector<Quat> pose(cmu->size(), kIdentityQuat);
  ASSERT_GE(source->SendTo(TestFrame(0, pose), test_in), 0);  // the first datagram announces the skeleton
  std::this_thread::sleep_for(100ms);

  SubscriptionRequest request;
  request.stream = "performer";
  request.character = "ipi";
  Result<client::Subscriber> subscriber = client::Subscriber::Subscribe(server.subscribers(), request);
  ASSERT_TRUE(subscriber.ok()) << subscriber.message();

  const Skeleton& humanik = *config.characters.at("humanik");
  const Skeleton& ipi = *config.characters.at("ipi");
  const Retarget to_humanik = BuildRetarget(*cmu, humanik, RetargetOptions{}, "humanik").value();
  const Retarget to_ipi = BuildRetarget(*cmu, ipi, RetargetOptions{}, "ipi").value();
  for (uint64_t sequence = 1; sequence <= 20; ++sequence) {
    pose[1] = FromGlm(glm::angleAxis(0.05 * static_cast<double>(sequence), glm::dvec3(0, 1, 0)));
    ASSERT_GE(source->SendTo(TestFrame(sequence, pose), test_in), 0);
    client::TargetFrame frame;
    ASSERT_TRUE(subscriber->WaitForFrame(sequence - 1, 2s, frame)) << "frame " << sequence << " reached the native subscriber";
    EXPECT_EQ(frame.sequence, sequence);
    std::vector<Quat> expected(to_ipi.table.target_joint_count);
    RetargetJob{&to_ipi.table, pose, Vec3(0.0f), expected, nullptr}.Run();
    ASSERT_EQ(frame.rotations.size(), expected.size());
    for (size_t j = 0; j < expected.size(); ++j) EXPECT_TRUE(test::RotationNear(frame.rotations[j], expected[j], 1e-5)) << j;
  }
  const std::vector<test::CollectedDatagram> sent = receiver.Wait(20);
  ASSERT_GE(sent.size(), 20u) << "the destination in the test format got every frame";
  const test::CollectedDatagram& last = sent.back();
  ASSERT_EQ(last.bytes.size(), 12 + 16 * humanik.size());
  EXPECT_EQ(std::memcmp(last.bytes.data(), "TOUT", 4), 0);
  uint64_t sequence = 0;
  std::memcpy(&sequence, last.bytes.data() + 4, 8);
  EXPECT_EQ(sequence, 20u);
  std::vector<Quat> got(humanik.size()), expected(humanik.size());
  std::memcpy(got.data(), last.bytes.data() + 12, 16 * got.size());
  RetargetJob{&to_humanik.table, pose, Vec3(0.0f), expected, nullptr}.Run();
  for (size_t j = 0; j < expected.size(); ++j) EXPECT_TRUE(test::RotationNear(got[j], expected[j], 1e-5)) << j;
}

TEST(Registry, TheConfigurationNamesTheRowsThereAre) {
  Result<server::ServerConfig> bad = server::ParseServerConfig("listen nosuch 127.0.0.1:1\n", "studio.conf");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("studio.conf:1:"), std::string::npos) << bad.message();
  EXPECT_NE(bad.message().find("ingress, subscribers, vmc"), std::string::npos) << bad.message();
  Result<server::ServerConfig> format = server::ParseServerConfig("destination 127.0.0.1:9 stream * character unity format nosuch\n", "studio.conf");
  ASSERT_FALSE(format.ok());
  EXPECT_NE(format.message().find("native, vmc"), std::string::npos) << format.message();
  // A listener kind takes the port its row gives when an address has none.
  Result<server::ServerConfig> vmc = server::ParseServerConfig("listen vmc 127.0.0.1\n", "studio.conf");
  ASSERT_TRUE(vmc.ok()) << vmc.message();
  EXPECT_EQ(vmc->AddressesOf("vmc"), std::vector<std::string>{"127.0.0.1"});
  EXPECT_EQ(ParseListenAddress(*FindListenerKind("vmc").value(), "127.0.0.1").value().port(), 39539);
  EXPECT_EQ(ParseListenAddress(*FindListenerKind("ingress").value(), "[::1]").value().port(), 47800);
}

}  // namespace
}  // namespace animera
