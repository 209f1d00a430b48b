// SPDX-License-Identifier: MIT
//
// The timing's parts on their own (timing_harness.h): the One-Euro filter against the scalar filter written
// from the paper, the pose history, delivery modes parsed, and the wake margin.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "timing/delivery.h"
#include "timing/wake_margin.h"
#include "timing_harness.h"

namespace animera::timing {
namespace {

using namespace harness;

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

}  // namespace
}  // namespace animera::timing
