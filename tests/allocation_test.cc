// SPDX-License-Identifier: MIT
//
// The frame path allocates nothing in steady state: a counting global allocator around the engine
// (receive, verify, sequence, retarget for two subscribers, stamp, finish) over a thousand frames.
#include <atomic>
#include <map>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "collecting_transmitter.h"
#include "native_client.h"
#include "io/skeleton_file.h"
#include "io/formats.h"
#include "engine/engine.h"
#include "protocols/native/decoder.h"
#include "protocols/native/messages.h"
#include "protocols/osc/osc.h"
#include "protocols/vmc/decoder.h"
#include "protocols/vmc/humanoid.h"
#include "server/config.h"
#include "test_support.h"
#include "protocols/registry/output_formats.h"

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

TEST(Allocation, AThreadRecordsTheStacksOfItsAllocationsOnlyWhileAsked) {
  test::ClearRecordedStacks();
  test::ThisThreadRecordsStacks()->store(true);
  for (int i = 0; i < 2; ++i) {
    std::vector<int> v;
    v.reserve(10);
    g_escape = v.data();
  }
  test::ThisThreadRecordsStacks()->store(false);
  std::vector<int> after;
  after.reserve(10);
  g_escape = after.data();
  EXPECT_EQ(test::RecordedStacks(), 2);
  test::PrintRecordedStacks();  // to stderr, for a failing test to show where it allocated
}

// With a pose board, every pose is also written to it (the viewer's feed), and that allocates nothing
// either; nor does the contacts pass after the kernel.
void ExpectSteadyStateAllocatesNothing(PoseBoard* board, bool contacts = false) {
  std::vector<std::unique_ptr<RetargetBuild>> builds;
  native::Decoder ingress_decoder(native::Port::kIngress), control_decoder(native::Port::kSubscribers, &DefaultOutputFormat());
  Engine engine(server::DefaultServerConfig(), [&](std::unique_ptr<RetargetBuild> b) { builds.push_back(std::move(b)); }, 1, board);
  std::map<uint16_t, std::vector<uint8_t>> tokens;  // the Challenge each client port was answered with
  test::CollectingTransmitter shell;
  shell.now = 2;
  shell.seen = [&](const Outbound& o) {
    if (auto t = test::ChallengeTokenOf(o.bytes)) tokens[o.to->port()] = std::move(*t);
  };
  Outbox out(shell, OutboxCapacity(engine.config()));
  auto feed = [&](std::vector<uint8_t>& d, bool ingress, const net::Endpoint& from) {
    Datagram in{std::span<uint8_t>(d), from, 2, false, 0};
    engine.OnDatagrams(std::span<Datagram>(&in, 1), ingress ? static_cast<IngressDecoder&>(ingress_decoder) : control_decoder, 2, out);
  };
  const Skeleton cmu = std::move(LoadCharacter(test::BuiltinCharacter("cmu.bvh"), SkeletonOnly()).value().skeleton);
  flatbuffers::FlatBufferBuilder b;
  native::BuildSkeletonAnnouncement(b, "mocap", 1, cmu);
  std::vector<uint8_t> announcement = Bytes(b);
  feed(announcement, true, net::Endpoint::LoopbackV4(1000));
  for (const char* rig : {"humanik", "ipi"}) {
    SubscriptionRequest r;
    r.stream = "mocap";
    r.character = rig;
    r.retarget.contacts = contacts;
    native::BuildSubscription(b, r);
    std::vector<uint8_t> s = Bytes(b);
    const net::Endpoint client = net::Endpoint::LoopbackV4(rig[0] == 'h' ? 2000 : 2001);
    feed(s, false, client);
    std::vector<uint8_t> proven = test::WithToken(s, tokens.at(client.port()));  // as a client answers the Challenge
    feed(proven, false, client);
  }
  for (auto& build : builds) {
    build->Run();
    engine.CompleteBuild(std::move(build), out);
  }
  ASSERT_EQ(engine.subscriber_count(), 2u);

  // Prebuilt frames (the receive slab in the server), and a heartbeat and a repeated announcement in
  // the middle, as a live session has.
  std::vector<std::vector<uint8_t>> frames;
  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  for (uint64_t i = 1; i <= 1100; ++i) {
    pose[3] = FromGlm(glm::angleAxis(0.001 * static_cast<double>(i), glm::dvec3(0, 1, 0)));
    // Captured at 120 Hz, so the contacts pass sees feet at rest, planted.
    native::BuildSourceFrame(b, {"mocap", i, 1, i * 8'333'333, i * 8'333'333, Vec3(0, 1, 0)}, pose);
    frames.push_back(Bytes(b));
  }
  SubscriptionRequest heartbeat;
  heartbeat.action = SubscriptionAction::kHeartbeat;
  heartbeat.stream = "mocap";
  heartbeat.token = tokens.at(2000);
  native::BuildSubscription(b, heartbeat);
  std::vector<uint8_t> heartbeat_bytes = Bytes(b);
  const net::Endpoint source = net::Endpoint::LoopbackV4(1000);
  for (size_t i = 0; i < 100; ++i) feed(frames[i], true, source);  // warm-up: builders reach their size
  engine.Tick(2, out);  // and the pose board's scene is published, once: it changes only with control traffic

  const uint64_t frames_out_before = out.counts().frames_out;
  const uint64_t before = test::Allocations();
  for (size_t i = 100; i < frames.size(); ++i) {
    feed(frames[i], true, source);
    if (i == 500) feed(heartbeat_bytes, false, net::Endpoint::LoopbackV4(2000));
    if (i == 700) feed(announcement, true, source);
    if (i % 100 == 0) engine.Tick(2, out);
  }
  const uint64_t allocations = test::Allocations() - before;
  EXPECT_EQ(out.counts().frames_out - frames_out_before, 2000u);  // 1000 frames to two subscribers
  EXPECT_EQ(allocations, 0u) << "heap allocations during 1000 frames in steady state";
  ::testing::Test::RecordProperty("allocations_per_1000_frames", std::to_string(allocations));
  if (board != nullptr) {
    const std::shared_ptr<const ObservedScene> scene = board->Scene();
    ASSERT_EQ(scene->streams.size(), 1u);
    ASSERT_EQ(scene->outputs.size(), 2u);
    std::vector<Quat> rotations;
    Vec3 root(0.0f);
    uint64_t writes = 0;
    for (const ObservedOutput& o : scene->outputs) {
      ASSERT_TRUE(o.track->Read(rotations, root, writes));
      EXPECT_EQ(writes, 1100u) << "every frame reached the board";
      ASSERT_EQ(o.contacts != nullptr, contacts);
      ObservedFeet feet;
      if (contacts) {
        ASSERT_TRUE(o.contacts->Read(feet));
        EXPECT_TRUE(feet[0].planted() && feet[1].planted()) << "feet at rest, planted, reached the board";
      }
    }
  }
}

TEST(Allocation, SteadyStateFramePathAllocatesNothing) { ExpectSteadyStateAllocatesNothing(nullptr); }

TEST(Allocation, SteadyStateFramePathWithContactsAllocatesNothing) { ExpectSteadyStateAllocatesNothing(nullptr, true); }

TEST(Allocation, SteadyStateFramePathWithAPoseBoardAllocatesNothing) {
  PoseBoard board;
  ExpectSteadyStateAllocatesNothing(&board);
}

TEST(Allocation, SteadyStateFramePathWithContactsAndAPoseBoardAllocatesNothing) {
  PoseBoard board;
  ExpectSteadyStateAllocatesNothing(&board, true);
}


// Deliveries other than latest: a clock output in the native format and a smoothed one in VMC, and a
// predicting one, each fed a thousand frames with the clock ticking between them; with timecode on, and
// every other source frame bringing a timecode of its own.
TEST(Allocation, SteadyStateClockAndPredictDeliveriesAllocateNothing) {
  std::vector<std::unique_ptr<RetargetBuild>> builds;
  server::ServerConfig config = server::DefaultServerConfig();
  const auto add = [&](uint16_t port, const char* character, const OutputFormat* format, timing::Delivery delivery) {
    Destination d;
    d.address = net::Endpoint::LoopbackV4(port);
    d.stream = "mocap";
    d.character = character;
    d.format = format;
    d.delivery = delivery;
    config.destinations.push_back(d);
  };
  timing::Delivery smoothed_clock = timing::ClockDelivery(60, 1);
  smoothed_clock.smooth = true;
  add(41000, "humanik", FindOutputFormat("native").value(), timing::ClockDelivery(90, 1));
  add(41001, "unity", FindOutputFormat("vmc").value(), smoothed_clock);
  add(41002, "ipi", FindOutputFormat("native").value(), timing::PredictDelivery(1));
  config.stream_skeletons["mocap"] = "cmu";
  config.timecode = timing::ParseTimecodeRate("29.97", true).value();
  Engine engine(std::move(config), [&](std::unique_ptr<RetargetBuild> b) { builds.push_back(std::move(b)); }, 1);
  native::Decoder decoder(native::Port::kIngress);
  test::CollectingTransmitter shell;
  shell.now = 2;
  size_t native_frames = 0, labelled = 0;
  shell.seen = [&](const Outbound& o) {
    if (native::Inspect(o.bytes).kind != native::MessageKind::kTargetFrame) return;
    ++native_frames;
    labelled += fb::GetTargetFrame(o.bytes.data())->timecode() != nullptr;
  };
  Outbox out(shell, OutboxCapacity(engine.config()));
  for (auto& build : builds) {
    build->Run();
    engine.CompleteBuild(std::move(build), out);
  }
  const Skeleton cmu = std::move(LoadCharacter(test::BuiltinCharacter("cmu.bvh"), SkeletonOnly()).value().skeleton);
  flatbuffers::FlatBufferBuilder b;
  std::vector<std::vector<uint8_t>> frames;
  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  constexpr uint64_t kPeriod = 8'333'333, kStart = 1'000'000'000;
  for (uint64_t i = 1; i <= 1100; ++i) {
    pose[3] = FromGlm(glm::angleAxis(0.01 * static_cast<double>(i), glm::dvec3(0, 1, 0)));
    const timing::Timecode own{1, 2, 3, static_cast<uint8_t>(i % 24), {24, 1}};
    native::BuildSourceFrame(b, {"mocap", i, 1, kStart + i * kPeriod, kStart + i * kPeriod, Vec3(0, 1, 0)}, pose,
                             i % 2 == 0 ? std::optional<timing::Timecode>(own) : std::nullopt);
    frames.push_back(Bytes(b));
  }
  const net::Endpoint source = net::Endpoint::LoopbackV4(1000);
  const auto step = [&](size_t i) {
    const uint64_t arrival = kStart + (i + 1) * kPeriod + 500'000;
    Datagram in{std::span<uint8_t>(frames[i]), source, arrival, false, 0};
    engine.OnDatagrams(std::span<Datagram>(&in, 1), decoder, arrival, out, 5'000'000'000);
    // The shell's clock: every deadline until the next frame arrives.
    for (uint64_t due = engine.NextClockDeadline(); due != 0 && due < arrival + kPeriod; due = engine.NextClockDeadline()) {
      engine.OnClock(std::max(due, arrival), out, 5'000'000'000);
    }
  };
  for (size_t i = 0; i < 100; ++i) step(i);  // warm-up
  const uint64_t frames_out_before = out.counts().frames_out;
  const uint64_t before = test::Allocations();
  for (size_t i = 100; i < frames.size(); ++i) {
    step(i);
    if (i % 100 == 0) engine.Tick(kStart + (i + 1) * kPeriod, out);
  }
  const uint64_t allocations = test::Allocations() - before;
  // 1000 source frames are 8.33 s: 750 ticks at 90 Hz, 500 at 60 Hz, and 1000 predicted frames.
  const uint64_t sent = out.counts().frames_out - frames_out_before;
  EXPECT_NEAR(static_cast<double>(sent), 2250.0, 3.0);
  EXPECT_EQ(allocations, 0u) << "heap allocations during 1000 frames with clock and predict deliveries";
  EXPECT_GT(native_frames, 1000u);
  EXPECT_EQ(labelled, native_frames) << "native frames that carried a timecode";
}

// VMC both ways: a performer's bundles in through the VMC decoder, retargeted onto the unity character
// for a VMC destination and onto HumanIK for a native subscriber.
TEST(Allocation, SteadyStateVmcInAndOutAllocatesNothing) {
  std::vector<std::unique_ptr<RetargetBuild>> builds;
  server::ServerConfig config = server::DefaultServerConfig();
  Destination vmc_out;
  vmc_out.address = net::Endpoint::LoopbackV4(39539);
  vmc_out.stream = "performer";
  vmc_out.character = "unity";
  vmc_out.format = FindOutputFormat("vmc").value();
  config.destinations.push_back(vmc_out);
  Engine engine(std::move(config), [&](std::unique_ptr<RetargetBuild> b) { builds.push_back(std::move(b)); }, 1);
  vmc::Decoder vmc_in({"performer", nullptr});
  native::Decoder control(native::Port::kSubscribers, &DefaultOutputFormat());
  std::vector<uint8_t> token;  // the Challenge the subscriber was answered with
  test::CollectingTransmitter shell;
  shell.now = 2;
  shell.seen = [&](const Outbound& o) {
    if (auto t = test::ChallengeTokenOf(o.bytes)) token = std::move(*t);
  };
  Outbox out(shell, OutboxCapacity(engine.config()));
  auto feed = [&](std::vector<uint8_t>& d, IngressDecoder& decoder, const net::Endpoint& from) {
    Datagram in{std::span<uint8_t>(d), from, 2, false, 0};
    engine.OnDatagrams(std::span<Datagram>(&in, 1), decoder, 2, out);
  };
  auto build_all = [&] {
    for (auto& build : builds) {
      build->Run();
      engine.CompleteBuild(std::move(build), out);
    }
    builds.clear();
  };
  // A performer's frames: every humanoid bone at its rest offset, the spine turning, in two bundles.
  const Skeleton& humanoid = vmc::Humanoid();
  std::vector<std::vector<uint8_t>> frames;
  std::vector<uint8_t> buffer(4096);
  for (int i = 0; i < 1100; ++i) {
    for (size_t half = 0; half < 2; ++half) {
      osc::Writer w(buffer);
      w.BeginBundle();
      for (size_t j = half * humanoid.size() / 2; j < (half == 0 ? humanoid.size() / 2 : humanoid.size()); ++j) {
        const Quat q = j == 1 ? FromGlm(glm::angleAxis(0.001 * i, glm::dvec3(0, 1, 0))) : kIdentityQuat;
        const Vec3 p = humanoid[j].offset;
        w.BeginMessage("/VMC/Ext/Bone/Pos", "sfffffff");
        w.AddString(humanoid[j].name);
        for (float v : {p.x, p.y, p.z, q.x, q.y, q.z, q.w}) w.AddFloat(v);
        w.EndMessage();
      }
      if (half == 1) {
        w.BeginMessage("/VMC/Ext/Blend/Apply", "");
        w.EndMessage();
      }
      w.EndBundle();
      ASSERT_FALSE(w.overflowed());
      frames.emplace_back(w.bytes().begin(), w.bytes().end());
    }
  }
  const net::Endpoint performer = net::Endpoint::LoopbackV4(39540);
  feed(frames[0], vmc_in, performer);
  feed(frames[1], vmc_in, performer);
  SubscriptionRequest r;
  r.stream = "performer";
  r.character = "humanik";
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, r);
  std::vector<uint8_t> subscription = Bytes(b);
  feed(subscription, control, net::Endpoint::LoopbackV4(2000));
  subscription = test::WithToken(subscription, token);
  feed(subscription, control, net::Endpoint::LoopbackV4(2000));
  build_all();
  ASSERT_EQ(engine.output_count(), 2u);
  for (size_t i = 2; i < 200; ++i) feed(frames[i], vmc_in, performer);  // warm-up: 99 frames (two bundles each)

  const uint64_t frames_out_before = out.counts().frames_out;
  const uint64_t datagrams_before = shell.datagrams;
  const uint64_t before = test::Allocations();
  for (size_t i = 200; i < frames.size(); ++i) {
    feed(frames[i], vmc_in, performer);
    if (i % 100 == 0) engine.Tick(2, out);
  }
  const uint64_t allocations = test::Allocations() - before;
  EXPECT_EQ(out.counts().frames_out - frames_out_before, 2000u) << "1000 frames, each to VMC and to the subscriber";
  EXPECT_EQ(shell.datagrams - datagrams_before, 1000u * 5) << "four VMC bundles and one TargetFrame per frame";
  EXPECT_EQ(allocations, 0u) << "heap allocations during 1000 frames in steady state";
  RecordProperty("allocations_per_1000_vmc_frames", std::to_string(allocations));
}

}  // namespace
}  // namespace animera::engine
