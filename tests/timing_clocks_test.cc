// SPDX-License-Identifier: MIT
//
// The source's clock against analytic motion (timing_harness.h): the transit floor, predict auto's
// horizon, clock delivery that never steps backwards, the clock mapping's offset and drift, a source
// restart, and frames without a capture time.
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "timing/delivery.h"
#include "timing_harness.h"

namespace animera::timing {
namespace {

using namespace harness;

TEST(TransitFloor, IsTheLeastMeasuredDelayOverItsWindow) {
  TransitFloor floor;
  EXPECT_EQ(floor.floor_ns(), 0);  // nothing measured
  floor.Observe(-1);
  EXPECT_EQ(floor.floor_ns(), 0);
  floor.Observe(9'000'000);
  floor.Observe(7'000'000);
  floor.Observe(-1);  // unmeasured frames are not counted
  floor.Observe(8'000'000);
  EXPECT_EQ(floor.floor_ns(), 7'000'000);
  // The least leaves the window after kWindow measured frames.
  for (size_t i = 0; i + 1 < TransitFloor::kWindow; ++i) floor.Observe(12'000'000);
  EXPECT_EQ(floor.floor_ns(), 8'000'000);
  floor.Observe(12'000'000);
  EXPECT_EQ(floor.floor_ns(), 12'000'000);
  floor.Restart();
  EXPECT_EQ(floor.floor_ns(), 0);
}

// predict auto predicts for the instant the pose will be seen: its horizon is the newest frame's true
// age at the sample (the clocks 1000 s apart, every frame 30 ms late plus up to 6 ms of jitter, the
// frames' send-to-receive delays measured) plus the declared display latency.
TEST(Timeline, PredictAutoAimsAtTheInstantThePoseIsSeen) {
  const SteadyMotion m = SteadyMotion::Random(5, 33, 3.0);
  Timeline timeline(5, TimelineOptions{});
  std::mt19937 rng(4);
  std::uniform_int_distribution<int64_t> jitter(0, 6'000'000);
  constexpr int64_t kSourceAhead = 1'000'000'000'000;  // source clock minus local clock
  constexpr int64_t kLatency = 30'000'000;
  int64_t receive = 0, capture_local = 0;
  for (uint64_t i = 0; i < 40; ++i) {
    capture_local = static_cast<int64_t>(i + 1) * kPeriod;
    const int64_t delay = kLatency + jitter(rng);
    receive = std::max(receive, capture_local + delay);
    const std::vector<Quat> pose = m.Pose(Seconds(capture_local));  // outlives the frame's span of it
    TimedFrame f = Frame(i, capture_local + kSourceAhead, receive, pose, m.RootAt(Seconds(capture_local)));
    f.transit_ns = receive - capture_local;
    ASSERT_TRUE(timeline.Add(f));
  }
  const int64_t now = receive + 2'500'000;
  std::vector<Quat> rotations(5);
  SampledPose out{rotations};
  for (double display_ms : {0.0, 15.0}) {
    DeliveryCursor cursor;
    ASSERT_TRUE(timeline.Sample(PredictAutoDelivery(display_ms), now, cursor, out));
    EXPECT_EQ(out.kind, SampleKind::kPredicted);
    const double seen = static_cast<double>(now - capture_local) + display_ms * 1e6;  // the true age when seen
    // Within 0.1 ms: the mapping's estimate rises by follow_ppm (200 ppm) between its lowest samples.
    EXPECT_NEAR(static_cast<double>(out.source_time_ns - (capture_local + kSourceAhead)), seen, 1e5) << display_ms;
  }
  // Without measured delays only the age past the earliest arrivals is known.
  Timeline unmeasured(5, TimelineOptions{});
  for (uint64_t i = 0; i < 3; ++i) {
    const int64_t t = static_cast<int64_t>(i + 1) * kPeriod;
    ASSERT_TRUE(unmeasured.Add(Frame(i, t + kSourceAhead, t + kLatency, m.Pose(Seconds(t)), m.RootAt(Seconds(t)))));
  }
  EXPECT_EQ(unmeasured.AgeAt(3 * kPeriod + kLatency + 1'000'000), 1'000'000);
}

TEST(Timeline, ClockDeliveryNeverStepsBackwards) {
  // Arrivals with heavy jitter, and a source that slows from 120 to 30 fps halfway: with a delay of 8
  // source frames, the delay in time grows faster than the clock advances while the period estimate
  // catches up, so (now - D) itself goes back. The instants delivered on a 144 Hz clock only go forward.
  const SteadyMotion m = SteadyMotion::Random(3, 8);
  Timeline timeline(3, {});
  std::mt19937 rng(17);
  std::exponential_distribution<double> jitter(1.0 / 6e6);  // mean 6 ms
  std::vector<Quat> rotations(3);
  SampledPose out{rotations};
  DeliveryCursor cursor;
  const Delivery clock = ClockDelivery(144, 8);
  const int64_t offset = 5'000'000'000;  // local = source + 5 s
  // The first ticks come before the first frame: held, and stamped with their own (negative) instants.
  int64_t last = std::numeric_limits<int64_t>::min(), next_tick = offset, arrival = 0, capture = 0, raw_last = 0;
  int raw_backwards = 0;
  for (uint64_t i = 0; i < 2000; ++i) {
    capture += i < 1000 ? kPeriod : 4 * kPeriod;
    arrival = std::max(arrival, capture + offset + static_cast<int64_t>(jitter(rng)));
    while (next_tick < arrival) {
      if (timeline.Sample(clock, next_tick, cursor, out)) {
        EXPECT_GE(out.source_time_ns, last) << "tick " << next_tick;
        last = out.source_time_ns;
        const int64_t raw = timeline.clock().ToSource(next_tick - std::llround(8 * timeline.period_ns()));
        raw_backwards += raw < raw_last;
        raw_last = raw;
      }
      next_tick += 1'000'000'000 / 144;
    }
    timeline.Add(Frame(i, capture, arrival, m.Pose(Seconds(capture)), m.RootAt(Seconds(capture))));
  }
  EXPECT_GT(raw_backwards, 3);  // the case the guard is for did occur
}

TEST(ClockMapping, RecoversOffsetAndFollowsDrift) {
  // source clock = c + (1 + r) * local; each frame's delay is 0.3 ms plus exponential jitter (mean 2 ms).
  for (double drift_ppm : {-150.0, -20.0, 0.0, 50.0, 150.0}) {
    ClockMapping mapping;
    std::mt19937 rng(static_cast<uint32_t>(drift_ppm + 1000));
    std::exponential_distribution<double> jitter(1.0 / 2e6);
    const double c = 123'456'789'000.0, r = drift_ppm * 1e-6;
    double worst = 0;
    for (int i = 0; i < 60 * 120; ++i) {  // 60 s at 120 fps
      const double local_capture = 10e9 + i * 8'333'333.0;
      const int64_t capture = static_cast<int64_t>(c + (1 + r) * local_capture);
      const int64_t receive = static_cast<int64_t>(local_capture + 300'000 + jitter(rng));
      mapping.Observe(capture, receive);
      // What the estimate should be: the local instant of the capture plus the least delay, 0.3 ms.
      const double truth = local_capture + 300'000 - static_cast<double>(capture);
      if (i > 120) worst = std::max(worst, std::abs(static_cast<double>(mapping.offset_ns()) - truth));
    }
    EXPECT_LT(worst, 500'000.0) << drift_ppm << " ppm";  // within half a millisecond throughout
  }
}

TEST(ClockMapping, RestartsOnAJumpOnly) {
  ClockMapping mapping;
  EXPECT_TRUE(mapping.Observe(1'000'000, 5'000'000));
  EXPECT_FALSE(mapping.Observe(2'000'000, 6'500'000));  // 0.5 ms slower: the same clock
  EXPECT_EQ(mapping.offset_ns(), 4'000'000 + 300);       // risen by 200 ppm of the 1.5 ms elapsed
  EXPECT_FALSE(mapping.Observe(3'000'000, 6'900'000));  // faster: the estimate drops to it
  EXPECT_EQ(mapping.offset_ns(), 3'900'000);
  EXPECT_TRUE(mapping.Observe(9'000'000'000, 7'000'000));  // 9 s away: another clock
  EXPECT_EQ(mapping.offset_ns(), 7'000'000 - 9'000'000'000);
}

TEST(Timeline, SourceRestartDoesNotJumpTheOutput) {
  // The motion goes on through a restart of the source: a new session whose capture clock starts 1000 s
  // further on. The clock output follows the motion on the local clock without a jump.
  const SteadyMotion m = SteadyMotion::Random(4, 2, 2.0);
  Timeline timeline(4, {});
  std::vector<Quat> rotations(4);
  SampledPose out{rotations};
  DeliveryCursor cursor;
  const Delivery clock = ClockDelivery(90, 1);
  const int64_t delay = 1'000'000;  // capture to receive
  int64_t tick = 0, last_local = std::numeric_limits<int64_t>::min();
  double worst = 0;
  for (uint64_t i = 0; i < 600; ++i) {
    const int64_t local_capture = static_cast<int64_t>(i) * kPeriod;
    const bool second_run = i >= 300;
    const int64_t capture = second_run ? local_capture + 1'000'000'000'000 : local_capture + 77;
    timeline.Add(Frame(second_run ? i - 300 : i, capture, local_capture + delay, m.Pose(Seconds(local_capture)),
                       m.RootAt(Seconds(local_capture)), second_run ? 2 : 1));
    while (tick < local_capture + delay + kPeriod / 2) {
      if (i > 2 && timeline.Sample(clock, tick, cursor, out)) {
        EXPECT_GE(out.local_time_ns, last_local);
        last_local = out.local_time_ns;
        // The pose is the motion's at the local instant it says (mapped: capture plus the least delay).
        worst = std::max(worst, WorstError(m, rotations, Seconds(out.local_time_ns - delay)));
      }
      tick += 1'000'000'000 / 90;
    }
  }
  EXPECT_EQ(timeline.restarts(), 1u);
  EXPECT_LT(worst, 1e-4);
}

TEST(Timeline, FramesWithoutACaptureTimeArePlacedAtTheirArrival) {
  // VMC carries no capture time (0): the receive time stands in, so the source timeline is ours.
  const SteadyMotion m = SteadyMotion::Random(2, 4);
  Timeline timeline(2, {});
  for (uint64_t i = 1; i <= 5; ++i) {
    const int64_t arrival = 3'000'000'000 + static_cast<int64_t>(i) * kPeriod;
    ASSERT_TRUE(timeline.Add(Frame(i, 0, arrival, m.Pose(Seconds(arrival)), m.RootAt(Seconds(arrival)))));
  }
  EXPECT_EQ(timeline.clock().offset_ns(), 0);
  std::vector<Quat> rotations(2);
  SampledPose out{rotations};
  DeliveryCursor cursor;
  ASSERT_TRUE(timeline.Sample(Delivery{}, 0, cursor, out));
  EXPECT_EQ(out.source_time_ns, 3'000'000'000 + 5 * kPeriod);
  EXPECT_EQ(out.local_time_ns, out.source_time_ns);
  const int64_t now = 3'000'000'000 + 5 * kPeriod + kPeriod / 2;  // half a frame after the newest arrival
  DeliveryCursor clock_cursor;  // its own: a cursor belongs to one consumer
  ASSERT_TRUE(timeline.Sample(ClockDelivery(90, 1), now, clock_cursor, out));
  EXPECT_EQ(out.kind, SampleKind::kInterpolated);
  EXPECT_EQ(out.source_time_ns, now - kPeriod);
  EXPECT_LT(WorstError(m, rotations, Seconds(now - kPeriod)), kFloatTolerance);
}

}  // namespace
}  // namespace animera::timing
