// SPDX-License-Identifier: MIT
//
// Delivery timing against analytic motion (timing_harness.h): each joint turns at a known angular velocity
// (or with a known angular acceleration about a fixed axis), so the true pose at any instant is a formula,
// and what the timeline delivers is checked against it sign-agnostically: interpolation, extrapolation,
// held frames, continuation and prediction, with no allocation. (timing_clocks_test.cc maps the source's
// clock, timing_parts_test.cc checks the One-Euro filter, the pose history, delivery modes and the wake
// margin on their own.)
#include "timing/delivery.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "timing/rotation_motion.h"
#include "timing_harness.h"

namespace animera::timing {
namespace {

using namespace harness;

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
