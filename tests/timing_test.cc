// SPDX-License-Identifier: MIT
//
// Delivery timing against analytic motion: each joint turns at a known angular velocity (or with a known
// angular acceleration about a fixed axis), so the true pose at any instant is a formula, and what the
// timeline delivers is checked against it sign-agnostically.
#include "timing/delivery.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "timing/rotation_motion.h"
#include "timing/wake_margin.h"

namespace animera::timing {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kFloatTolerance = 2e-6;  // radians: a few float roundings of a unit quaternion
constexpr int64_t kPeriod = 8'333'333;     // 120 fps

// The oracle: rotation about a unit axis by an angle, in double, written out from the definition.
glm::dquat AxisAngle(glm::dvec3 axis, double angle) {
  axis = glm::normalize(axis);
  return glm::dquat(std::cos(angle / 2), axis.x * std::sin(angle / 2), axis.y * std::sin(angle / 2), axis.z * std::sin(angle / 2));
}

// Joint j turns about axis_j at omega_j rad/s from rest rotation start_j: q_j(t) = exp(t w / 2) start_j.
struct SteadyMotion {
  std::vector<glm::dvec3> axes;
  std::vector<double> omega;
  std::vector<glm::dquat> start;
  glm::dvec3 root_start{1, 2, 3}, root_velocity{30, -10, 5};  // units per second

  static SteadyMotion Random(size_t joints, uint32_t seed, double max_omega = 6.0) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n;
    std::uniform_real_distribution<double> u(-max_omega, max_omega);
    SteadyMotion m;
    for (size_t j = 0; j < joints; ++j) {
      m.axes.push_back(glm::normalize(glm::dvec3(n(rng), n(rng), n(rng))));
      m.omega.push_back(u(rng));
      m.start.push_back(glm::normalize(glm::dquat(n(rng), n(rng), n(rng), n(rng))));
    }
    return m;
  }
  Quat At(size_t j, double seconds) const { return FromGlm(AxisAngle(axes[j], omega[j] * seconds) * start[j]); }
  Vec3 RootAt(double seconds) const { return Vec3(root_start + root_velocity * seconds); }
  std::vector<Quat> Pose(double seconds) const {
    std::vector<Quat> pose;
    for (size_t j = 0; j < axes.size(); ++j) pose.push_back(At(j, seconds));
    return pose;
  }
};

double Seconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

TimedFrame Frame(uint64_t sequence, int64_t capture, int64_t receive, const std::vector<Quat>& pose, Vec3 root,
                 uint64_t session = 7) {
  return TimedFrame{session, sequence, capture, receive, pose, root};
}

// The worst joint's angle between a sample and the motion at `seconds`.
double WorstError(const SteadyMotion& m, const std::vector<Quat>& got, double seconds) {
  double worst = 0;
  for (size_t j = 0; j < got.size(); ++j) worst = std::max(worst, Angle(got[j], m.At(j, seconds)));
  return worst;
}

TEST(RotationMotion, SlerpTakesTheShortWay) {
  const Quat a = FromGlm(AxisAngle({0, 0, 1}, 0.0));
  const Quat b = FromGlm(AxisAngle({0, 0, 1}, 1.0));
  const Quat minus_b{-b.x, -b.y, -b.z, -b.w};  // the same rotation, the other half of the hypersphere
  for (double s : {0.25, 0.5, 0.75}) {
    EXPECT_NEAR(Angle(Slerp(a, minus_b, s), FromGlm(AxisAngle({0, 0, 1}, s))), 0.0, kFloatTolerance) << s;
    EXPECT_NEAR(Angle(a, Slerp(a, minus_b, s)), s, kFloatTolerance) << s;
  }
  // 350 degrees one way is 10 degrees the other: the short arc turns by -10 degrees.
  const Quat c = FromGlm(AxisAngle({1, 0, 0}, 350.0 * kPi / 180));
  EXPECT_NEAR(Angle(Slerp(a, c, 0.5), FromGlm(AxisAngle({1, 0, 0}, -5.0 * kPi / 180))), 0.0, kFloatTolerance);
}

TEST(RotationMotion, ContinueStopsAtTheTurnLimit) {
  const Quat a = FromGlm(AxisAngle({0, 1, 0}, 0.0)), b = FromGlm(AxisAngle({0, 1, 0}, 0.3));
  EXPECT_NEAR(Angle(Continue(a, b, 2.0, 10.0), FromGlm(AxisAngle({0, 1, 0}, 0.9))), 0.0, kFloatTolerance);
  EXPECT_NEAR(Angle(Continue(a, b, 2.0, 0.2), FromGlm(AxisAngle({0, 1, 0}, 0.5))), 0.0, kFloatTolerance);
  EXPECT_NEAR(Angle(Continue(a, a, 3.0, 10.0), a), 0.0, kFloatTolerance);  // no motion: no step
}

TEST(Timeline, InterpolationIsExactForConstantAngularVelocity) {
  // Joint counts that exercise nothing special here but catch indexing: 1, 3, 31.
  for (size_t joints : {size_t{1}, size_t{3}, size_t{31}}) {
    const SteadyMotion m = SteadyMotion::Random(joints, 11 + static_cast<uint32_t>(joints));
    Timeline timeline(joints, {});
    for (uint64_t i = 0; i < 10; ++i) {
      const int64_t t = 1'000'000'000 + static_cast<int64_t>(i) * kPeriod;
      ASSERT_TRUE(timeline.Add(Frame(i, t, t + 500'000, m.Pose(Seconds(t)), m.RootAt(Seconds(t)))));
    }
    std::vector<Quat> rotations(joints);
    SampledPose out{rotations};
    std::mt19937 rng(3);
    std::uniform_int_distribution<int64_t> when(1'000'000'000, 1'000'000'000 + 9 * kPeriod);
    int interpolated = 0;
    for (int k = 0; k < 200; ++k) {
      const int64_t t = when(rng);
      ASSERT_TRUE(timeline.SampleAt(t, 0, out));
      EXPECT_EQ(out.source_time_ns, t);
      interpolated += out.kind == SampleKind::kInterpolated;
      EXPECT_LT(WorstError(m, rotations, Seconds(t)), kFloatTolerance) << "t " << t;
      const Vec3 root = m.RootAt(Seconds(t));
      EXPECT_NEAR(out.root.x, root.x, 1e-4);
      EXPECT_NEAR(out.root.y, root.y, 1e-4);
      EXPECT_NEAR(out.root.z, root.z, 1e-4);
    }
    EXPECT_GT(interpolated, 190);  // the cases checked are between frames, not on them
  }
}

TEST(Timeline, InterpolationUnderAccelerationIsLinearInAngleBetweenFrames) {
  // theta(t) = alpha t^2 / 2 about one axis: slerp between two frames moves the angle linearly, so at a
  // fraction s of the way it is theta_a + s (theta_b - theta_a), which is the truth minus
  // alpha s (1 - s) dt^2 / 2.
  const double alpha = 40.0;  // rad/s^2
  const glm::dvec3 axis(1, 2, -1);
  const auto theta = [&](double t) { return alpha * t * t / 2; };
  Timeline timeline(1, {});
  for (uint64_t i = 0; i < 6; ++i) {
    const int64_t t = static_cast<int64_t>(i) * kPeriod + kPeriod;
    const std::vector<Quat> pose{FromGlm(AxisAngle(axis, theta(Seconds(t))))};
    ASSERT_TRUE(timeline.Add(Frame(i, t, t, pose, Vec3(0))));
  }
  std::vector<Quat> rotations(1);
  SampledPose out{rotations};
  for (double s : {0.1, 0.5, 0.9}) {
    const int64_t a = 3 * kPeriod, b = 4 * kPeriod;
    const int64_t t = a + static_cast<int64_t>(s * kPeriod);
    const double exact_s = static_cast<double>(t - a) / static_cast<double>(b - a);
    ASSERT_TRUE(timeline.SampleAt(t, 0, out));
    const double expected = theta(Seconds(a)) + exact_s * (theta(Seconds(b)) - theta(Seconds(a)));
    EXPECT_NEAR(Angle(rotations[0], FromGlm(AxisAngle(axis, expected))), 0.0, kFloatTolerance);
    const double truth_gap = alpha * exact_s * (1 - exact_s) * Seconds(kPeriod) * Seconds(kPeriod) / 2;
    EXPECT_NEAR(Angle(rotations[0], FromGlm(AxisAngle(axis, theta(Seconds(t))))), truth_gap, kFloatTolerance);
  }
}

TEST(Timeline, ExtrapolationIsExactWithinItsBoundThenHolds) {
  const SteadyMotion m = SteadyMotion::Random(7, 5, 3.0);
  TimelineOptions full_speed;
  full_speed.continuation_gain = 1;
  Timeline timeline(7, full_speed);
  for (uint64_t i = 0; i < 4; ++i) {
    const int64_t t = static_cast<int64_t>(i + 1) * kPeriod;
    ASSERT_TRUE(timeline.Add(Frame(i, t, t, m.Pose(Seconds(t)), m.RootAt(Seconds(t)))));
  }
  const int64_t newest = 4 * kPeriod, bound = 2 * kPeriod;
  std::vector<Quat> rotations(7);
  SampledPose out{rotations};
  for (int64_t past : {kPeriod / 3, kPeriod, 2 * kPeriod}) {
    ASSERT_TRUE(timeline.SampleAt(newest + past, bound, out));
    EXPECT_EQ(out.kind, SampleKind::kExtrapolated);
    EXPECT_EQ(out.source_time_ns, newest + past);
    EXPECT_LT(WorstError(m, rotations, Seconds(newest + past)), kFloatTolerance);
    EXPECT_NEAR(out.root.x, m.RootAt(Seconds(newest + past)).x, 1e-4);
  }
  // Past the bound: the pose at the bound, held, and it says so; stamped with the instant it stands for.
  for (int64_t past : {2 * kPeriod + 1, 5 * kPeriod, 100 * kPeriod}) {
    ASSERT_TRUE(timeline.SampleAt(newest + past, bound, out));
    EXPECT_EQ(out.kind, SampleKind::kHeld);
    EXPECT_EQ(out.source_time_ns, newest + past);
    EXPECT_EQ(out.local_time_ns, timeline.clock().ToLocal(newest + past));
    EXPECT_LT(WorstError(m, rotations, Seconds(newest + bound)), kFloatTolerance);
  }
  // No bound: the newest frame held. Before the oldest frame: the oldest, held. Both stamped as asked.
  ASSERT_TRUE(timeline.SampleAt(newest + kPeriod, 0, out));
  EXPECT_EQ(out.kind, SampleKind::kHeld);
  EXPECT_EQ(out.source_time_ns, newest + kPeriod);
  EXPECT_LT(WorstError(m, rotations, Seconds(newest)), kFloatTolerance);
  ASSERT_TRUE(timeline.SampleAt(kPeriod / 2, bound, out));
  EXPECT_EQ(out.kind, SampleKind::kHeld);
  EXPECT_EQ(out.source_time_ns, kPeriod / 2);
  EXPECT_LT(WorstError(m, rotations, Seconds(kPeriod)), kFloatTolerance);
}

// A clock that outruns its source: each held frame says it stands for its own tick's instant, one tick
// after the one before, never the hold limit again and again (docs/timing.md, Late data).
TEST(Timeline, HeldClockFramesAreStampedWithTheirTicksInstant) {
  const SteadyMotion m = SteadyMotion::Random(3, 6);
  Timeline timeline(3, {});
  for (uint64_t i = 0; i < 4; ++i) {
    const int64_t t = static_cast<int64_t>(i + 1) * kPeriod;
    ASSERT_TRUE(timeline.Add(Frame(i, t, t, m.Pose(Seconds(t)), m.RootAt(Seconds(t)))));
  }
  std::vector<Quat> rotations(3);
  SampledPose out{rotations};
  DeliveryCursor cursor;
  const Delivery clock = ClockDelivery(100, 0);
  const int64_t tick = 10'000'000;
  size_t held = 0;
  for (int64_t now = 4 * kPeriod + 3 * kPeriod; now < 4 * kPeriod + 20 * kPeriod; now += tick) {
    ASSERT_TRUE(timeline.Sample(clock, now, cursor, out));
    ASSERT_EQ(out.kind, SampleKind::kHeld);
    EXPECT_EQ(out.source_time_ns, timeline.clock().ToSource(now));
    EXPECT_EQ(out.local_time_ns, now);
    ++held;
  }
  EXPECT_GT(held, 10u);
  // A prediction with one frame has no motion to continue: held, and it still stands for newest + H.
  Timeline single(3, {});
  ASSERT_TRUE(single.Add(Frame(0, kPeriod, kPeriod, m.Pose(Seconds(kPeriod)), m.RootAt(Seconds(kPeriod)))));
  ASSERT_TRUE(single.Predict(kPeriod, out));
  EXPECT_EQ(out.kind, SampleKind::kHeld);
  EXPECT_EQ(out.source_time_ns, 2 * kPeriod);
}

// The default continuation carries a share g of the speed: past the newest frame by p, the pose is the
// motion's at newest + g p (and the root's too), while the sample still says it stands for newest + p.
TEST(Timeline, ContinuationCarriesTheGainsShareOfTheSpeed) {
  const SteadyMotion m = SteadyMotion::Random(7, 8, 3.0);
  TimelineOptions options;
  const double g = options.continuation_gain;
  ASSERT_GT(g, 0.0);
  ASSERT_LT(g, 1.0);
  Timeline timeline(7, options);
  for (uint64_t i = 0; i < 4; ++i) {
    const int64_t t = static_cast<int64_t>(i + 1) * kPeriod;
    ASSERT_TRUE(timeline.Add(Frame(i, t, t, m.Pose(Seconds(t)), m.RootAt(Seconds(t)))));
  }
  const int64_t newest = 4 * kPeriod;
  std::vector<Quat> rotations(7);
  SampledPose out{rotations};
  for (int64_t past : {kPeriod / 3, kPeriod}) {
    ASSERT_TRUE(timeline.SampleAt(newest + past, kPeriod, out));
    EXPECT_EQ(out.kind, SampleKind::kExtrapolated);
    EXPECT_EQ(out.source_time_ns, newest + past);
    EXPECT_LT(WorstError(m, rotations, Seconds(newest) + g * Seconds(past)), kFloatTolerance);
    EXPECT_GT(WorstError(m, rotations, Seconds(newest + past)), 100 * kFloatTolerance);
    EXPECT_NEAR(out.root.x, m.RootAt(Seconds(newest) + g * Seconds(past)).x, 1e-4);
  }
}

TEST(Timeline, ExtrapolationTurnsNoJointBeyondTheLimit) {
  TimelineOptions options;
  options.continuation_gain = 1;
  options.max_turn_radians = 0.1;
  Timeline timeline(1, options);
  const glm::dvec3 axis(0, 0, 1);
  ASSERT_TRUE(timeline.Add(Frame(0, kPeriod, kPeriod, {FromGlm(AxisAngle(axis, 0.0))}, Vec3(0))));
  ASSERT_TRUE(timeline.Add(Frame(1, 2 * kPeriod, 2 * kPeriod, {FromGlm(AxisAngle(axis, 0.08))}, Vec3(0))));
  std::vector<Quat> rotations(1);
  SampledPose out{rotations};
  ASSERT_TRUE(timeline.SampleAt(4 * kPeriod, 2 * kPeriod, out));  // 0.16 rad more at that speed
  EXPECT_NEAR(Angle(rotations[0], FromGlm(AxisAngle(axis, 0.18))), 0.0, kFloatTolerance);
}

TEST(Timeline, PredictionIsExactUndampedAndFollowsTheDampingLawAndTheGain) {
  const SteadyMotion m = SteadyMotion::Random(9, 21, 4.0);
  for (const auto& [damping_frames, gain] : {std::pair{0.0, 1.0}, std::pair{4.0, 1.0}, std::pair{4.0, 0.5}, std::pair{0.0, 0.25}}) {
    TimelineOptions options;
    options.prediction_damping_frames = damping_frames;
    options.prediction_gain = gain;
    Timeline timeline(9, options);
    for (uint64_t i = 0; i < 12; ++i) {
      const int64_t t = static_cast<int64_t>(i + 1) * kPeriod;
      ASSERT_TRUE(timeline.Add(Frame(i, t, t, m.Pose(Seconds(t)), m.RootAt(Seconds(t)))));
    }
    ASSERT_NEAR(timeline.period_ns(), static_cast<double>(kPeriod), 1.0);
    std::vector<Quat> rotations(9);
    SampledPose out{rotations};
    const int64_t newest = 12 * kPeriod;
    for (double h_frames : {0.5, 1.0, 3.0}) {
      const Delivery predict = PredictDelivery(h_frames);
      DeliveryCursor cursor;
      ASSERT_TRUE(timeline.Sample(predict, 0, cursor, out));
      const double h = h_frames * Seconds(kPeriod);
      const double tau = damping_frames * Seconds(kPeriod);
      const double travelled = gain * (tau > 0 ? tau * (1 - std::exp(-h / tau)) : h);
      EXPECT_EQ(out.kind, SampleKind::kPredicted);
      EXPECT_NEAR(static_cast<double>(out.source_time_ns), static_cast<double>(newest) + h * 1e9, 2.0);
      EXPECT_LT(WorstError(m, rotations, Seconds(newest) + travelled), kFloatTolerance) << damping_frames << " " << h_frames;
      if (damping_frames > 0 || gain < 1) {
        EXPECT_GT(WorstError(m, rotations, Seconds(newest) + h), 1e-4);  // damping or the gain did act
      }
    }
    // Bounded: a horizon past max_prediction_seconds predicts only that far.
    ASSERT_TRUE(timeline.Predict(10'000'000'000, out));
    EXPECT_EQ(out.source_time_ns, newest + static_cast<int64_t>(options.max_prediction_seconds * 1e9));
  }
}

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

// The scalar One-Euro filter, written from the paper for the oracle.
struct ScalarOneEuro {
  OneEuroOptions o;
  bool started = false;
  double x = 0, dx = 0, last_t = 0;
  static double Alpha(double fc, double dt) {
    const double tau = 1.0 / (2 * kPi * fc);
    return 1.0 / (1.0 + tau / dt);
  }
  double Filter(double t, double value) {
    if (!started) {
      started = true;
      x = value;
      last_t = t;
      return x;
    }
    const double dt = t - last_t;
    last_t = t;
    dx += Alpha(o.derivative_cutoff_hz, dt) * (std::abs(value - x) / dt - dx);
    x += Alpha(o.min_cutoff_hz + o.beta * dx, dt) * (value - x);
    return x;
  }
};

TEST(OneEuro, OnOneAxisEqualsTheScalarFilterOnTheAngle) {
  const OneEuroOptions options{.min_cutoff_hz = 1.2, .beta = 0.7, .derivative_cutoff_hz = 1.0};
  OneEuroFilter filter(1, options);
  ScalarOneEuro scalar{options};
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::uniform_int_distribution<int64_t> dt(4'000'000, 12'000'000);
  const glm::dvec3 axis(0.3, -1, 0.2);
  int64_t t = 0;
  double worst = 0;
  for (int i = 0; i < 1000; ++i) {
    t += dt(rng);
    const double angle = std::sin(Seconds(t) * 3.0) + noise(rng);  // within (-pi, pi): no wrap
    std::vector<Quat> frame{FromGlm(AxisAngle(axis, angle))};
    Vec3 root(static_cast<float>(angle));
    filter.Filter(t, frame, root);
    const double expected = scalar.Filter(Seconds(t), angle);
    worst = std::max(worst, Angle(frame[0], FromGlm(AxisAngle(axis, expected))));
  }
  EXPECT_LT(worst, 1e-5);
}

TEST(OneEuro, SteadiesAJointAtRest) {
  OneEuroFilter filter(1, {});
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 1.0 * kPi / 180);  // 1 degree
  const glm::dvec3 axis(0, 1, 0);
  double raw = 0, smoothed = 0;
  for (int i = 0; i < 2000; ++i) {
    const double angle = noise(rng);
    std::vector<Quat> frame{FromGlm(AxisAngle(axis, angle))};
    Vec3 root(0.0f);
    filter.Filter(static_cast<int64_t>(i) * kPeriod, frame, root);
    if (i < 100) continue;
    raw += angle * angle;
    smoothed += std::pow(Angle(frame[0], FromGlm(AxisAngle(axis, 0.0))), 2);
  }
  EXPECT_LT(std::sqrt(smoothed), std::sqrt(raw) / 3);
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

TEST(PoseHistory, KeepsTheNewestAndOnlyMovesForward) {
  PoseHistory h(2, 3);
  const std::vector<Quat> pose(2);
  EXPECT_TRUE(h.Push(10, pose, Vec3(0)));
  EXPECT_FALSE(h.Push(10, pose, Vec3(0)));
  EXPECT_FALSE(h.Push(5, pose, Vec3(0)));
  EXPECT_FALSE(h.Push(20, std::vector<Quat>(3), Vec3(0)));
  for (int64_t t : {20, 30, 40}) EXPECT_TRUE(h.Push(t, pose, Vec3(static_cast<float>(t))));
  ASSERT_EQ(h.size(), 3u);
  EXPECT_EQ(h.oldest().time_ns, 20);
  EXPECT_EQ(h.newest().time_ns, 40);
  EXPECT_EQ(h.newest().root.x, 40.0f);
  h.Shift(-15);
  EXPECT_EQ(h.oldest().time_ns, 5);
  EXPECT_EQ(h.at(1).time_ns, 15);
}

TEST(Delivery, ParsesEachModeAndNamesWhatIsWrong) {
  EXPECT_EQ(ParseDelivery("latest")->mode, DeliveryMode::kLatest);
  Result<Delivery> clock = ParseDelivery("clock 90 delay 1.5 smooth 2 0.25");
  ASSERT_TRUE(clock) << clock.message();
  EXPECT_EQ(clock->mode, DeliveryMode::kClock);
  EXPECT_EQ(clock->rate_hz, 90);
  EXPECT_EQ(clock->delay_frames, 1.5);
  EXPECT_TRUE(clock->smooth);
  EXPECT_EQ(clock->smoothing.min_cutoff_hz, 2);
  EXPECT_EQ(clock->smoothing.beta, 0.25);
  EXPECT_EQ(ParseDelivery("clock 60")->delay_frames, 1.0);
  EXPECT_EQ(ParseDelivery("predict 0.5")->horizon_frames, 0.5);
  EXPECT_TRUE(ParseDelivery("predict auto")->horizon_auto);
  EXPECT_EQ(ParseDelivery("predict auto")->display_latency_ms, 0.0);
  EXPECT_EQ(*ParseDelivery("predict auto display 20 smooth"), [] {
    Delivery d = PredictAutoDelivery(20);
    d.smooth = true;
    return d;
  }());
  EXPECT_NE(ParseDelivery("predict auto display").message().find("display latency"), std::string::npos);
  EXPECT_NE(ParseDelivery("predict auto display 5000").message().find("0 to 1000"), std::string::npos);
  for (const char* text : {"latest", "clock 144 delay 0.5", "predict 1 smooth 1.5 0.5", "clock 90 delay 1 smooth 3 0",
                           "predict auto", "predict auto display 12.5 smooth 2 0.5"}) {
    Result<Delivery> d = ParseDelivery(text);
    ASSERT_TRUE(d) << text;
    EXPECT_EQ(*ParseDelivery(FormatDelivery(*d)), *d) << text;
  }
  EXPECT_NE(ParseDelivery("clock").message().find("needs a rate"), std::string::npos);
  EXPECT_NE(ParseDelivery("clock fast").message().find("'fast'"), std::string::npos);
  EXPECT_NE(ParseDelivery("clock 5000").message().find("1 to 1000"), std::string::npos);
  EXPECT_NE(ParseDelivery("predict 1 later").message().find("'later'"), std::string::npos);
  EXPECT_NE(ParseDelivery("often").message().find("'often'"), std::string::npos);
}

TEST(WakeMargin, CoversTheRecentWorstLatenessThenDecaysBackWithinBounds) {
  WakeMargin m;  // 200 us to 2 ms, 50 us headroom, 0.995 per wake
  EXPECT_EQ(m.margin(), 200'000u);
  uint64_t t = 1'000'000'000;
  for (int i = 0; i < 100; ++i) m.Woke(t, t + 20'000);  // wakes 20 us late: the floor covers them
  EXPECT_EQ(m.margin(), 200'000u);
  m.Woke(t, t + 400'000);  // one 400 us late
  EXPECT_EQ(m.margin(), 650'000u);
  m.Woke(t, t + 5'000);  // the next one is on time: the worst decays by 0.995 only
  EXPECT_NEAR(static_cast<double>(m.margin()), 1.5 * 400'000 * 0.995 + 50'000, 1.0);
  for (int i = 0; i < 1000; ++i) m.Woke(t, t);  // 1000 on time: back to the floor
  EXPECT_EQ(m.margin(), 200'000u);
  m.Woke(t, t + 50'000'000);  // 50 ms late (a suspended machine): capped
  EXPECT_EQ(m.margin(), 2'000'000u);
  m.Woke(t + 10, t);  // woke before the plan: not late
  EXPECT_EQ(m.margin(), 2'000'000u);
}

// However late the wakes, the spin before a deadline is at most a quarter of the time since the one
// before it: fast or many clocks cannot make the loop spin a whole core.
TEST(WakeMargin, SpinsAtMostAQuarterOfTheGapBetweenDeadlines) {
  WakeMargin m;
  const uint64_t t = 1'000'000'000;
  m.Woke(t, t + 5'000'000);  // late wakes: the margin goes to its 2 ms ceiling
  ASSERT_EQ(m.margin(), 2'000'000u);
  EXPECT_EQ(m.MarginBefore(11'111'111), 2'000'000u);  // 90 Hz: the whole margin fits
  EXPECT_EQ(m.MarginBefore(1'000'000), 250'000u);     // 1000 Hz: a quarter of its period
  EXPECT_EQ(m.MarginBefore(100'000), 25'000u);        // ten 1000 Hz clocks out of phase
  EXPECT_EQ(m.MarginBefore(UINT64_MAX), 2'000'000u);  // no deadline before it
}

TEST(Timeline, AddAndSampleAllocateNothing) {
  const SteadyMotion m = SteadyMotion::Random(55, 1);
  TimelineOptions options;
  options.smooth = true;
  Timeline timeline(55, options);
  std::vector<std::vector<Quat>> poses;
  for (int i = 0; i < 1000; ++i) poses.push_back(m.Pose(i * Seconds(kPeriod)));
  std::vector<Quat> rotations(55);
  SampledPose out{rotations};
  DeliveryCursor cursors[3];
  const Delivery modes[3] = {Delivery{}, ClockDelivery(90, 1), PredictDelivery(1)};
  const uint64_t before = test::Allocations();
  int samples = 0;
  for (uint64_t i = 0; i < 1000; ++i) {
    const int64_t t = static_cast<int64_t>(i) * kPeriod;
    timeline.Add(Frame(i, t, t + 1'000'000, poses[i], Vec3(0)));
    for (int k = 0; k < 3; ++k) samples += timeline.Sample(modes[k], t + 1'000'000, cursors[k], out);
  }
  EXPECT_EQ(test::Allocations() - before, 0u);
  EXPECT_EQ(samples, 3000);
}

}  // namespace
}  // namespace animera::timing
