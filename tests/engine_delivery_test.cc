// SPDX-License-Identifier: MIT
//
// The server engine without sockets (engine_harness.h): shared outputs, deliveries (predict, clocks), and
// timecode.
#include "engine_harness.h"

namespace animera::engine {
namespace {

using namespace harness;

// --- Shared outputs ---------------------------------------------------------------------------------

TEST(Engine, IdenticalSubscribersShareOneKernelRunAndOneDatagram) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  const net::Endpoint a = net::Endpoint::LoopbackV4(41001), b = net::Endpoint::LoopbackV4(41002);
  h.Control(Subscribe("mocap", "humanik"), a);
  h.Control(Subscribe("mocap", "humanik"), b);
  EXPECT_EQ(h.builds.size(), 1u) << "one build for both";
  h.RunBuilds();
  ASSERT_EQ(Acks(h).size(), 2u);
  EXPECT_EQ(Acks(h)[0].status, AckStatus::kOk);
  EXPECT_EQ(Acks(h)[1].status, AckStatus::kOk);
  EXPECT_EQ(h.engine.subscriber_count(), 2u);
  EXPECT_EQ(h.engine.output_count(), 1u);

  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  pose[3] = FromGlm(glm::angleAxis(0.5, glm::dvec3(1, 0, 0)));
  h.sent.clear();
  const uint64_t runs = h.engine.stats().kernel_runs;
  h.Ingress({Frame("mocap", 1, pose)});
  EXPECT_EQ(h.engine.stats().kernel_runs, runs + 1);
  EXPECT_EQ(h.out.counts().frames_out, 2u);
  ASSERT_EQ(h.sent.size(), 2u);
  EXPECT_EQ(h.sent[0], h.sent[1]) << "the same bytes to each address";

  // Other options are another output: computed and sent on their own.
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, false), net::Endpoint::LoopbackV4(41003));
  h.RunBuilds();
  EXPECT_EQ(h.engine.output_count(), 2u);
  h.sent.clear();
  h.Ingress({Frame("mocap", 2, pose)});
  EXPECT_EQ(h.engine.stats().kernel_runs, runs + 3);
  const auto frames = Frames(h);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_NE(frames[0]->retarget_generation(), frames[2]->retarget_generation());
}

TEST(Engine, AnotherDeliveryIsAnotherOutputAndTheSameOneIsShared) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), net::Endpoint::LoopbackV4(41001));
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::ClockDelivery(90, 1)), net::Endpoint::LoopbackV4(41002));
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::ClockDelivery(90, 1)), net::Endpoint::LoopbackV4(41003));
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::PredictDelivery(1)), net::Endpoint::LoopbackV4(41004));
  h.RunBuilds();
  EXPECT_EQ(h.engine.subscriber_count(), 4u);
  EXPECT_EQ(h.engine.output_count(), 3u) << "latest, clock 90 (shared by two), predict 1";
  // On arrival only latest and predict send; the clock sends on its ticks, to both of its subscribers.
  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.sent.clear();
  h.Ingress({Frame("mocap", 1, pose)});
  EXPECT_EQ(h.sent.size(), 2u);
  ASSERT_NE(h.engine.NextClockDeadline(), 0u);
  h.sent.clear();
  h.OnClock(h.engine.NextClockDeadline() + 1'000'000);
  EXPECT_EQ(h.sent.size(), 2u);
  EXPECT_EQ(h.sent[0], h.sent[1]) << "one clock output, the same bytes to each address";
}

// Each frame 21 ms old on arrival (1 ms from capture to send, 20 ms on the network), its send time on a
// clock the server's agrees with: predict auto stamps it for 21 ms plus the declared display latency
// past its capture; a frame whose send time is not believable (over a second old) adds nothing measured.
TEST(Engine, PredictAutoAimsEachFrameAtItsAgePlusTheDisplayLatency) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::PredictAutoDelivery(5)), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const auto frame = [&](uint64_t sequence, uint64_t capture, uint64_t send) {
    flatbuffers::FlatBufferBuilder b;
    native::BuildSourceFrame(b, {"mocap", sequence, 7, capture, send, Vec3(0)}, pose);
    h.sent.clear();
    h.Ingress({Bytes(b)});
    const auto frames = Frames(h);
    return frames.size() == 1 ? static_cast<int64_t>(frames[0]->pose_time_ns() - capture) : int64_t{-1};
  };
  for (uint64_t i = 1; i <= 5; ++i) {
    h.now += 10 * kMs;
    EXPECT_EQ(frame(i, h.now - 21 * kMs, h.now - 20 * kMs), static_cast<int64_t>(26 * kMs)) << i;
  }
  Harness unmeasured;
  unmeasured.Ingress({Announcement("mocap", cmu)});
  unmeasured.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::PredictAutoDelivery(5)),
                     unmeasured.client);
  unmeasured.RunBuilds();
  flatbuffers::FlatBufferBuilder b;
  native::BuildSourceFrame(b, {"mocap", 1, 7, unmeasured.now - 2'000 * kMs, unmeasured.now - 2'000 * kMs, Vec3(0)}, pose);
  unmeasured.Ingress({Bytes(b)});
  ASSERT_EQ(Frames(unmeasured).size(), 1u);
  EXPECT_EQ(Frames(unmeasured)[0]->pose_time_ns() - (unmeasured.now - 2'000 * kMs), 5 * kMs);
}

TEST(Engine, AClockSkipsTheTicksItMissedAndStopsWhenItsStreamIsStale) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::ClockDelivery(100, 1)), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 1, pose)});
  const auto tick = [&](uint64_t at) {
    h.sent.clear();
    h.now = at;  // sent as soon as made
    h.OnClock(at);
    return h.sent.size();
  };
  const uint64_t start = h.now;
  EXPECT_EQ(tick(start), 1u);  // a clock that has not ticked is due at once
  const uint64_t next = h.engine.NextClockDeadline();
  EXPECT_EQ(next, start + 10 * kMs);
  EXPECT_EQ(tick(next - 1), 0u) << "not before its deadline";
  EXPECT_EQ(tick(next), 1u);
  // The loop was away for 55 ms: one frame, not five, and the next deadline keeps the clock's phase.
  EXPECT_EQ(tick(next + 55 * kMs), 1u);
  EXPECT_EQ(h.engine.NextClockDeadline(), next + 60 * kMs);
  // The server stage counts from the tick, not from the frame's arrival 65 ms before.
  EXPECT_LT(h.out.counts().server.max(), kMs);
  // No frame for stream_timeout_ms: the stream is stale and its clock stops.
  h.now += 2'000 * kMs;
  h.Tick();
  EXPECT_EQ(h.engine.NextClockDeadline(), 0u);
  EXPECT_EQ(tick(h.now), 0u);
  h.Ingress({Frame("mocap", 2, pose)});  // and starts again with the stream
  EXPECT_NE(h.engine.NextClockDeadline(), 0u);
}

std::vector<uint8_t> FrameWithTimecode(uint64_t sequence, std::span<const Quat> rotations, std::optional<timing::Timecode> timecode) {
  flatbuffers::FlatBufferBuilder b;
  native::BuildSourceFrame(b, {"mocap", sequence, 7, 10, 20, Vec3(0.0f)}, rotations, timecode);
  return Bytes(b);
}

ServerConfig WithTimecode(const char* rate) {
  ServerConfig config = DefaultServerConfig();
  config.timecode = timing::ParseTimecodeRate(rate, false).value();
  return config;
}

std::string TimecodeOf(const fb::TargetFrame* frame) {
  const std::optional<timing::Timecode> t = native::FromWire(frame->timecode());
  return t ? timing::FormatTimecode(*t) + " at " + timing::FormatTimecodeRate(t->rate) : "none";
}

constexpr uint64_t kHourNs = 3'600'000 * kMs;

TEST(Engine, WithoutATimecodeSettingFramesCarryNone) {
  Harness h;
  const Skeleton cmu = Cmu();
  SubscribeHumanik(h, cmu);
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({FrameWithTimecode(1, pose, timing::Timecode{1, 2, 3, 4, {}})});
  ASSERT_EQ(Frames(h).size(), 1u);
  EXPECT_EQ(Frames(h)[0]->timecode(), nullptr);
  // The frame's bytes have no room for one: the encoder lays out what it did before timecode.
  Harness with(WithTimecode("25"));
  SubscribeHumanik(with, cmu);
  with.Ingress({FrameWithTimecode(1, pose, std::nullopt)});
  ASSERT_EQ(Frames(with).size(), 1u);
  EXPECT_NE(Frames(with)[0]->timecode(), nullptr);
  EXPECT_GT(with.sent.back().size(), h.sent.back().size());
}

TEST(Engine, AReloadThatTurnsTimecodeOnOrOffRebuildsTheOutputs) {
  Harness h;
  const Skeleton cmu = Cmu();
  SubscribeHumanik(h, cmu);
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const auto labelled = [&](uint64_t sequence) {
    h.sent.clear();
    h.Ingress({FrameWithTimecode(sequence, pose, std::nullopt)});
    EXPECT_EQ(Frames(h).size(), 1u);
    return !Frames(h).empty() && Frames(h)[0]->timecode() != nullptr;
  };
  EXPECT_FALSE(labelled(1));
  h.Reconfigure(WithTimecode("25"));
  h.RunBuilds();
  EXPECT_TRUE(labelled(2));
  h.Reconfigure(DefaultServerConfig());
  h.RunBuilds();
  EXPECT_FALSE(labelled(3));
}

TEST(Engine, AFrameCarriesTheSourcesTimecodeElseItsArrivalsOnTheServerClock) {
  Harness h(WithTimecode("25"));
  // The server clock reads 10:00:00.040 (UTC) at h.now: the second frame of 10:00:00 at 25.
  h.wall_minus_local = static_cast<int64_t>(10 * kHourNs + 40 * kMs) - static_cast<int64_t>(h.now);
  const Skeleton cmu = Cmu();
  SubscribeHumanik(h, cmu);
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const auto sent = [&](std::vector<uint8_t> frame) {
    h.sent.clear();
    h.Ingress({std::move(frame)});
    EXPECT_EQ(Frames(h).size(), 1u);
    return Frames(h).empty() ? "no frame" : TimecodeOf(Frames(h)[0]);
  };
  // The source's, counting at the server's rate where it says none (NatNet's), or converted from its own.
  EXPECT_EQ(sent(FrameWithTimecode(1, pose, timing::Timecode{1, 2, 3, 4, {}})), "01:02:03:04 at 25");
  EXPECT_EQ(sent(FrameWithTimecode(2, pose, timing::Timecode{1, 2, 3, 49, {50, 1}})), "01:02:03:24 at 25");
  // None, or one that is no label at its rate: the arrival's on the server clock.
  EXPECT_EQ(sent(FrameWithTimecode(3, pose, std::nullopt)), "10:00:00:01 at 25");
  EXPECT_EQ(sent(FrameWithTimecode(4, pose, timing::Timecode{1, 2, 3, 25, {}})), "10:00:00:01 at 25");
  h.now += 40 * kMs;
  EXPECT_EQ(sent(FrameWithTimecode(5, pose, std::nullopt)), "10:00:00:02 at 25");
}

TEST(Engine, AClockFrameCarriesItsTicksTimecodeNotTheSources) {
  Harness h(WithTimecode("25"));
  h.wall_minus_local = static_cast<int64_t>(10 * kHourNs) - static_cast<int64_t>(h.now);  // h.now is 10:00:00.000
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::ClockDelivery(100, 1)), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({FrameWithTimecode(1, pose, timing::Timecode{1, 2, 3, 4, {}})});
  const uint64_t start = h.now;
  const auto tick = [&](uint64_t at) {
    h.sent.clear();
    h.now = at;
    h.OnClock(at);
    EXPECT_EQ(Frames(h).size(), 1u);
    return Frames(h).empty() ? "no frame" : TimecodeOf(Frames(h)[0]);
  };
  EXPECT_EQ(tick(start), "10:00:00:00 at 25");
  EXPECT_EQ(tick(start + 30 * kMs), "10:00:00:00 at 25");
  EXPECT_EQ(tick(start + 40 * kMs), "10:00:00:01 at 25");
  EXPECT_EQ(tick(start + kHourNs), "11:00:00:00 at 25");
}

// An aligned clock's tick the loop wakes for late still sends the pose and timecode of the grid
// instant it was due at, then skips to the next grid instant after the wake (docs/timing.md). The
// same for a destination's `align realtime` and a subscription's, which the wire carries.
class AlignedTick : public ::testing::TestWithParam<bool> {};

TEST_P(AlignedTick, WokenLateSendsTheInstantItWasDueAtThenSkipsToTheNext) {
  const bool subscribed = GetParam();
  ServerConfig config = WithTimecode("50");
  timing::Delivery aligned = timing::ClockDelivery(50, 1);
  aligned.align_realtime = true;
  if (!subscribed) {
    config.destinations.push_back({net::Endpoint::LoopbackV4(41500), "mocap", "humanik", {}, FindOutputFormat("native").value(), aligned});
  }
  Harness h(std::move(config));
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  if (subscribed) h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, aligned), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 1, pose)});
  const uint64_t start = h.now;
  h.wall_minus_local = static_cast<int64_t>(10 * kHourNs) - static_cast<int64_t>(start);  // start is 10:00:00.000, on the grid
  const auto tick = [&](uint64_t at) {
    h.sent.clear();
    h.now = at;
    h.OnClock(at);
    return Frames(h).size() == 1 ? TimecodeOf(Frames(h)[0]) : std::to_string(Frames(h).size()) + " frames";
  };
  EXPECT_EQ(tick(start), "0 frames") << "the first call only finds the grid";
  EXPECT_EQ(h.engine.NextClockDeadline(), start + 20 * kMs);
  EXPECT_EQ(tick(start + 20 * kMs), "10:00:00:01 at 50");
  EXPECT_EQ(h.engine.NextClockDeadline(), start + 40 * kMs);
  // Woken 50 ms after the tick at 40 ms: that tick's frame, one, then the grid instant after the wake.
  EXPECT_EQ(tick(start + 90 * kMs), "10:00:00:02 at 50");
  EXPECT_EQ(h.engine.NextClockDeadline(), start + 100 * kMs);
  EXPECT_EQ(tick(start + 100 * kMs), "10:00:00:05 at 50");
}

INSTANTIATE_TEST_SUITE_P(Engine, AlignedTick, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& p) { return p.param ? "Subscription" : "Destination"; });

// The rotation a fraction `s` of the way from `a` to `b`, the short way: the textbook formula in
// double, sharing no code with the server's.
Quat ShortSlerp(const Quat& a, const Quat& b, double s) {
  const glm::dquat qa = glm::normalize(ToGlmD(a));
  glm::dquat qb = glm::normalize(ToGlmD(b));
  if (glm::dot(qa, qb) < 0) qb = -qb;
  // The half angle from the chord, which keeps its digits where acos of a dot product near 1 does not.
  const double theta = 2.0 * std::asin(std::min(1.0, glm::length(qb - qa) / 2.0));
  if (theta < 1e-12) return a;
  const glm::dquat q = qa * (std::sin((1 - s) * theta) / std::sin(theta)) + qb * (std::sin(s * theta) / std::sin(theta));
  return FromGlm(glm::normalize(q));
}

// A clock output's frame is the interpolation of the retargeted frames around its instant, on every
// joint, from the first tick on. humanik's Spine reads CMU's LowerBack and Spine, its Head Neck1 and
// Head: slerping each source joint and multiplying is not the slerp of the product.
TEST(Engine, ClockFramesInterpolateTheRetargetedFramesOnEveryJoint) {
  const Result<BvhFile> capture = LoadBvh(test::Capture("01_01.bvh"));
  ASSERT_TRUE(capture.ok()) << capture.message();
  const Skeleton& cmu = capture->skeleton;
  Harness h;
  const Skeleton& humanik = *h.engine.config().characters.at("humanik");
  const Retarget offline = BuildRetarget(cmu, humanik, RetargetOptions{}, "test").value();
  ASSERT_FALSE(offline.table.chains.empty()) << "the case needs joints driven by a product of source joints";
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::ClockDelivery(90, 1)), h.client);
  h.RunBuilds();

  // 120 fps on the server's own clock (capture = receive), ticks at 90 Hz between the frames.
  const uint64_t period = 8'333'333, start = h.now;
  std::vector<std::vector<Quat>> retargeted;
  std::vector<Vec3> roots;
  size_t ticks = 0, interpolated = 0;
  double worst = 0, worst_root = 0;
  for (size_t f = 0; f < 120; ++f) {
    h.now = start + f * period;
    std::vector<Quat> target(humanik.size());
    Vec3 root(0.0f);
    RetargetJob{&offline.table, capture->motion.Frame(f), capture->motion.root_positions[f], target, &root}.Run();
    retargeted.push_back(std::move(target));
    roots.push_back(root);
    flatbuffers::FlatBufferBuilder b;
    native::BuildSourceFrame(b, {"mocap", f + 1, 7, h.now, h.now, capture->motion.root_positions[f]}, capture->motion.Frame(f));
    h.Ingress({Bytes(b)});
    for (uint64_t due = h.engine.NextClockDeadline(); due != 0 && std::max(due, h.now) < h.now + period;
         due = h.engine.NextClockDeadline()) {
      h.sent.clear();
      h.OnClock(std::max(due, h.now));
      const std::vector<const fb::TargetFrame*> frames = Frames(h);
      ASSERT_EQ(frames.size(), 1u);
      ++ticks;
      // Where the stamped instant lies among the frames sent so far.
      const double at = static_cast<double>(static_cast<int64_t>(frames[0]->pose_time_ns()) - static_cast<int64_t>(start)) /
                        static_cast<double>(period);
      ASSERT_GE(at, -2.5) << "at most the default period (1/60 s) before the first frame";
      ASSERT_LE(at, static_cast<double>(f)) << "the instant is never past the newest frame here (delay 1)";
      const size_t a = at <= 0 ? 0 : std::min(static_cast<size_t>(at), f);
      const double s = at <= 0 ? 0 : at - static_cast<double>(a);
      interpolated += s > 0;
      const size_t b_index = std::min(a + 1, f);
      const std::span<const Quat> got = native::Rotations(*frames[0]);
      ASSERT_EQ(got.size(), humanik.size());
      for (size_t j = 0; j < got.size(); ++j) {
        const double e = AngleBetween(got[j], ShortSlerp(retargeted[a][j], retargeted[b_index][j], s));
        worst = std::max(worst, e);
      }
      const Vec3 want_root = roots[a] + (roots[b_index] - roots[a]) * static_cast<float>(s);
      worst_root = std::max(worst_root, static_cast<double>(glm::length(native::ToVec3(frames[0]->root_position()) - want_root)));
    }
  }
  EXPECT_GT(ticks, 85u);
  EXPECT_GT(interpolated, ticks / 2);
  EXPECT_LT(worst, 1e-6) << "radians, the worst joint of any tick";
  EXPECT_LT(worst_root, 1e-4) << "target units";
}

// With contacts on, a clock output's frame is the interpolation of the contacts pass's frames (the
// offline retarget with contacts) around its instant: the timeline holds the corrected legs.
TEST(Engine, ClockFramesWithContactsInterpolateTheOfflineRetargetWithContacts) {
  Harness h;
  const ContactsCase c;
  h.Ingress({Announcement("mocap", c.capture.skeleton)});
  h.Control(c.Subscription(timing::ClockDelivery(90, 1)), h.client);
  h.RunBuilds();

  constexpr size_t kFrames = 240;
  const Motion want = c.Offline(0, kFrames);
  const uint64_t start = h.now;
  std::vector<int64_t> times;  // each frame's instant, as the player stamps it
  for (size_t f = 0; f < kFrames; ++f) times.push_back(static_cast<int64_t>(start) + contacts::FrameTimeNs(f, c.capture.motion.frame_time));
  size_t ticks = 0, interpolated = 0;
  double worst = 0;
  for (size_t f = 0; f < kFrames; ++f) {
    h.now = static_cast<uint64_t>(times[f]);  // the server's clock is the capture's: capture = receive
    h.Ingress({c.Played(f, f + 1, 7, start, 0)});
    const uint64_t next = f + 1 < kFrames ? static_cast<uint64_t>(times[f + 1]) : h.now + 8'333'333;
    for (uint64_t due = h.engine.NextClockDeadline(); due != 0 && std::max(due, h.now) < next; due = h.engine.NextClockDeadline()) {
      h.sent.clear();
      h.OnClock(std::max(due, h.now));
      const std::vector<const fb::TargetFrame*> frames = Frames(h);
      ASSERT_EQ(frames.size(), 1u);
      const int64_t at = static_cast<int64_t>(frames[0]->pose_time_ns());
      if (at < times[0] || at > times[f]) continue;  // held before the first frame, or past the newest
      ++ticks;
      const size_t a = static_cast<size_t>(std::upper_bound(times.begin(), times.begin() + static_cast<ptrdiff_t>(f) + 1, at) - times.begin()) - 1;
      const size_t b = std::min(a + 1, f);
      const double s = b == a ? 0.0 : static_cast<double>(at - times[a]) / static_cast<double>(times[b] - times[a]);
      interpolated += s > 0;
      const std::span<const Quat> got = native::Rotations(*frames[0]);
      ASSERT_EQ(got.size(), want.joint_count);
      for (size_t j = 0; j < got.size(); ++j) worst = std::max(worst, AngleBetween(got[j], ShortSlerp(want.Frame(a)[j], want.Frame(b)[j], s)));
    }
  }
  EXPECT_GT(ticks, 150u);
  EXPECT_GT(interpolated, ticks / 2);
  EXPECT_LT(worst, 1e-6) << "radians, the worst joint of any tick";
}

// 744 proven subscribers on 12 hosts, each asking for a 1000 Hz clock of its own (another delay each),
// would cost 16 million joints a second if all were served. The clock budgets hold them to theirs, in all
// and per host, and a live subscriber of the stream keeps every frame while the clocks run.
TEST(Engine, ClockDeliveriesAreBoundedInAllAndPerHost) {
  const size_t hosts = 12, per_host = 62;
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);  // the live subscriber
  h.RunBuilds();
  for (size_t i = 0; i < hosts * per_host; ++i) {
    h.now += 25 * kMs;  // within each host's request budget
    const std::string host = "127.0.1." + std::to_string(1 + i / per_host);
    const net::Endpoint from = net::Endpoint::Parse(host + ":" + std::to_string(45000 + i % per_host)).value();
    h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::ClockDelivery(1000, 0.01 * static_cast<double>(i))),
              from);
    h.RunBuilds();
  }
  const EngineConfig& config = h.engine.config();
  const double per_output = 1000.0 * static_cast<double>(std::max<size_t>(config.characters.at("humanik")->size(), kMinClockJoints));
  const size_t clocks = h.engine.output_count() - 1;
  EXPECT_EQ(clocks, static_cast<size_t>(config.max_clock_joint_rate / per_output));
  EXPECT_EQ(h.drops(DropReason::kSubscriptionLimit), hosts * per_host - clocks);
  size_t per_host_refusals = 0, total_refusals = 0;
  for (const AckInfo& ack : Acks(h)) {
    per_host_refusals += ack.message.find("(max_clock_joint_rate_per_host)") != std::string::npos;
    total_refusals += ack.message.find("(max_clock_joint_rate)") != std::string::npos;
  }
  EXPECT_GT(per_host_refusals, 0u);
  EXPECT_GT(total_refusals, 0u);
  EXPECT_EQ(per_host_refusals + total_refusals, hosts * per_host - clocks);

  // One second of the stream at 120 fps, every clock tick in between served.
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.sent.clear();
  size_t live = 0, clock_frames = 0;
  const uint64_t start = h.now;
  for (uint64_t f = 0; f < 120; ++f) {
    h.now = start + f * 8'333'333;
    h.Ingress({Frame("mocap", f + 1, pose)});
    for (uint64_t due = h.engine.NextClockDeadline(); due != 0 && std::max(due, h.now) < h.now + 8'333'333;
         due = h.engine.NextClockDeadline()) {
      h.OnClock(std::max(due, h.now));
    }
    for (size_t i = 0; i < h.sent.size(); ++i) ++(h.sent_to[i] == h.client ? live : clock_frames);
    h.sent.clear();
  }
  EXPECT_EQ(live, 120u) << "the live subscriber keeps every frame";
  EXPECT_LE(static_cast<double>(clock_frames), config.max_clock_joint_rate / static_cast<double>(kMinClockJoints));
  EXPECT_GE(clock_frames, clocks * 990) << "the clocks that were accepted run";
}

}  // namespace
}  // namespace animera::engine
