// SPDX-License-Identifier: MIT
//
// The frame path allocates nothing in steady state: a counting global allocator around the engine
// (receive, verify, sequence, retarget for two subscribers, stamp, finish) over a thousand frames.
#include <atomic>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "io/skeleton_file.h"
#include "io/formats.h"
#include "engine/engine.h"
#include "protocols/native/decoder.h"
#include "protocols/native/messages.h"
#include "server/config.h"
#include "test_support.h"

namespace {
void* volatile g_escape = nullptr;
}  // namespace

namespace animera::engine {
namespace {

std::vector<uint8_t> Bytes(const flatbuffers::FlatBufferBuilder& b) { return {b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()}; }

TEST(Allocation, CountingAllocatorSeesAllocations) {
  const uint64_t before = test::Allocations();
  std::vector<int> v;
  v.reserve(1000);
  g_escape = v.data();  // the allocation may not be elided once its address escapes
  EXPECT_EQ(test::Allocations(), before + 1);  // the counter works, so a zero below means something
}

TEST(Allocation, SteadyStateFramePathAllocatesNothing) {
  std::vector<std::unique_ptr<RetargetBuild>> builds;
  native::Decoder ingress_decoder(native::Port::kIngress), control_decoder(native::Port::kSubscribers);
  Engine engine(server::DefaultServerConfig(), [&](std::unique_ptr<RetargetBuild> b) { builds.push_back(std::move(b)); }, 1);
  std::vector<char> ok(64, 1);
  auto finish = [&] {
    engine.StampSendTime(2);
    engine.FinishSend(std::span<const char>(ok).first(engine.outgoing().size()));
  };
  auto feed = [&](std::vector<uint8_t>& d, bool ingress, const net::Endpoint& from) {
    Datagram in{std::span<uint8_t>(d), from, 2, false, 0};
    engine.OnDatagrams(std::span<Datagram>(&in, 1), ingress ? static_cast<IngressDecoder&>(ingress_decoder) : control_decoder, 2);
    finish();
  };
  const Skeleton cmu = std::move(LoadCharacter(test::BuiltinCharacter("cmu.bvh"), false).value().skeleton);
  flatbuffers::FlatBufferBuilder b;
  native::BuildSkeletonAnnouncement(b, "mocap", 1, cmu);
  std::vector<uint8_t> announcement = Bytes(b);
  feed(announcement, true, net::Endpoint::LoopbackV4(1000));
  for (const char* rig : {"humanik", "ipi"}) {
    SubscriptionRequest r;
    r.stream = "mocap";
    r.character = rig;
    native::BuildSubscription(b, r);
    std::vector<uint8_t> s = Bytes(b);
    feed(s, false, net::Endpoint::LoopbackV4(rig[0] == 'h' ? 2000 : 2001));
  }
  for (auto& build : builds) {
    build->Run();
    engine.CompleteBuild(std::move(build));
    finish();
  }
  ASSERT_EQ(engine.subscriber_count(), 2u);

  // Prebuilt frames (the receive slab in the server), and a heartbeat and a repeated announcement in
  // the middle, as a live session has.
  std::vector<std::vector<uint8_t>> frames;
  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  for (uint64_t i = 1; i <= 1100; ++i) {
    pose[3] = FromGlm(glm::angleAxis(0.001 * static_cast<double>(i), glm::dvec3(0, 1, 0)));
    native::BuildSourceFrame(b, {"mocap", i, 1, i, i, Vec3(0, 1, 0)}, pose);
    frames.push_back(Bytes(b));
  }
  SubscriptionRequest heartbeat;
  heartbeat.action = SubscriptionAction::kHeartbeat;
  heartbeat.stream = "mocap";
  native::BuildSubscription(b, heartbeat);
  std::vector<uint8_t> heartbeat_bytes = Bytes(b);
  const net::Endpoint source = net::Endpoint::LoopbackV4(1000);
  for (size_t i = 0; i < 100; ++i) feed(frames[i], true, source);  // warm-up: builders reach their size

  const uint64_t frames_out_before = engine.stats().frames_out;
  const uint64_t before = test::Allocations();
  for (size_t i = 100; i < frames.size(); ++i) {
    feed(frames[i], true, source);
    if (i == 500) feed(heartbeat_bytes, false, net::Endpoint::LoopbackV4(2000));
    if (i == 700) feed(announcement, true, source);
    if (i % 100 == 0) engine.Tick(2);
  }
  const uint64_t allocations = test::Allocations() - before;
  EXPECT_EQ(engine.stats().frames_out - frames_out_before, 2000u);  // 1000 frames to two subscribers
  EXPECT_EQ(allocations, 0u) << "heap allocations during 1000 frames in steady state";
  RecordProperty("allocations_per_1000_frames", std::to_string(allocations));
}

}  // namespace
}  // namespace animera::engine
