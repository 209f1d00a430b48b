// SPDX-License-Identifier: MIT
//
// `delivery clock RATE ... align realtime`: a clock's ticks on the wall clock's grid. Two servers on
// loopback, started at different moments and fed the same source frames, each with a clock destination
// at 50 Hz: every frame goes out within a few milliseconds after a grid instant, and the two servers'
// frames of the same grid instant carry the same pose instant. Also the tick rule itself.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <map>
#include <optional>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "client/sender.h"
#include "loopback.h"
#include "protocols/native/messages.h"
#include "server/config.h"
#include "test_support.h"
#include "timing/delivery.h"
#include "timing/timecode.h"

namespace animera {
namespace {

using namespace std::chrono_literals;

int64_t WallMinusMonotonic() {
  timespec wall{}, mono{};
  clock_gettime(CLOCK_REALTIME, &wall);
  clock_gettime(CLOCK_MONOTONIC, &mono);
  return (static_cast<int64_t>(wall.tv_sec) - static_cast<int64_t>(mono.tv_sec)) * 1'000'000'000 + (wall.tv_nsec - mono.tv_nsec);
}

TEST(AlignedClock, TheNextTickIsTheNextWholePeriodOfTheWallClock) {
  // Wall = local + 1000: local 9'000 is wall 10'000, on the grid of 2'500, so the next is wall 12'500.
  EXPECT_EQ(timing::NextAlignedTick(9'000, 2'500, 1'000), 11'500u);
  EXPECT_EQ(timing::NextAlignedTick(9'001, 2'500, 1'000), 11'500u);
  EXPECT_EQ(timing::NextAlignedTick(11'499, 2'500, 1'000), 11'500u);
  // A wall clock behind the local one.
  EXPECT_EQ(timing::NextAlignedTick(10'000, 3'000, -4'000), 13'000u);  // wall 6'000 is on the grid: the next one
  EXPECT_EQ(timing::ParseDelivery("clock 90 delay 1 align realtime").value().align_realtime, true);
  const timing::Delivery aligned = timing::ParseDelivery("clock 90 align realtime smooth").value();
  EXPECT_EQ(timing::ParseDelivery(timing::FormatDelivery(aligned)).value(), aligned);
  EXPECT_NE(timing::FormatDelivery(aligned).find(" align realtime"), std::string::npos);
  EXPECT_FALSE(timing::ParseDelivery("clock 90 align wall").ok());
}

struct Tick {
  uint64_t pose_time_ns;
  uint64_t send_ns;
  std::optional<timing::Timecode> timecode;
};

// The frames one collector got, by grid instant (the wall clock's period number at the send).
std::map<int64_t, Tick> ByGridInstant(const std::vector<test::CollectedDatagram>& got, uint64_t period_ns, int64_t wall_minus_mono,
                                      std::vector<uint64_t>& lateness_ns) {
  std::map<int64_t, Tick> ticks;
  for (const test::CollectedDatagram& d : got) {
    if (native::Inspect(d.bytes).kind != native::MessageKind::kTargetFrame) continue;
    const fb::TargetFrame& f = *fb::GetTargetFrame(d.bytes.data());
    const int64_t wall = static_cast<int64_t>(f.server_send_time_ns()) + wall_minus_mono;
    const int64_t instant = wall / static_cast<int64_t>(period_ns);
    lateness_ns.push_back(static_cast<uint64_t>(wall % static_cast<int64_t>(period_ns)));
    ticks[instant] = {f.pose_time_ns(), f.server_send_time_ns(), native::FromWire(f.timecode())};
  }
  return ticks;
}

TEST(AlignedClock, TwoServersFedTheSameSourceEmitTheSamePoseInstantAtTheSameTick) {
  constexpr uint64_t kPeriodNs = 20'000'000;  // 50 Hz
  test::DatagramCollector first_out, second_out;
  std::optional<test::RunningServer> servers[2];
  const test::DatagramCollector* outs[2] = {&first_out, &second_out};
  for (int k = 0; k < 2; ++k) {
    // Timecode at 50 frames a second: every tick falls on the first nanosecond of a frame, where a
    // tick's instant a nanosecond early would be labelled with the frame before.
    const std::string line = "timecode 50\ndestination " + outs[k]->endpoint().ToString() +
                             " stream walk character humanik delivery clock 50 delay 1 align realtime\n";
    servers[k].emplace(server::ParseServerConfig(line, "aligned.conf").value());
    // Started 7 ms apart: an unaligned clock would tick 7 ms apart too.
    std::this_thread::sleep_for(7ms);
  }
  const Skeleton& cmu = *server::DefaultServerConfig().characters.at("cmu");
  client::SenderOptions same_run;
  same_run.session = 42;
  std::vector<client::Sender> senders;
  for (auto& s : servers) senders.push_back(client::Sender::Open(s->ingress(), "walk", same_run).value());
  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 150; ++i) {  // 1.5 s at 100 Hz, the same bytes to both
    if (i % 25 == 0) {
      for (auto& sender : senders) ASSERT_TRUE(sender.Announce(cmu).ok());
    }
    pose[1] = FromGlm(glm::angleAxis(0.01 * i, glm::dvec3(0, 1, 0)));
    const uint64_t capture = net::MonotonicNowNs();
    for (auto& sender : senders) ASSERT_TRUE(sender.SendFrame(pose, Vec3(0.0f), capture).ok());
    std::this_thread::sleep_until(start + (i + 1) * 10ms);
  }
  std::this_thread::sleep_for(50ms);
  servers[0].reset();
  servers[1].reset();
  const int64_t offset = WallMinusMonotonic();
  std::vector<uint64_t> late[2];
  const std::map<int64_t, Tick> a = ByGridInstant(first_out.Wait(1u << 30, 0ms), kPeriodNs, offset, late[0]);
  const std::map<int64_t, Tick> b = ByGridInstant(second_out.Wait(1u << 30, 0ms), kPeriodNs, offset, late[1]);
  ASSERT_GE(a.size(), 40u);
  ASSERT_GE(b.size(), 40u);
  // Frames leave a little after their grid instant (the wake, the sample, the send): the median well
  // under a millisecond; unaligned ticks would fall anywhere in the 20 ms period.
  uint64_t median[2], worst_late[2];
  for (int k = 0; k < 2; ++k) {
    std::sort(late[k].begin(), late[k].end());
    median[k] = late[k][late[k].size() / 2];
    worst_late[k] = late[k].back();
    EXPECT_LT(median[k], 1'000'000u) << "ns after the grid instant, median, server " << k;
  }
  // Each tick's timecode is its grid instant's time of day (UTC), at 50 frames a second. A frame is
  // filed under the grid instant it was sent in, so one sent more than a period late (an overloaded
  // machine: 60 ms once) is filed under a later instant than the tick it carries; it must carry an
  // earlier one, never a later, and such frames must be rare. The rest are compared across servers.
  const auto on_time = [](int64_t instant, const Tick& tick) {
    const timing::Timecode& t = *tick.timecode;
    const int64_t labelled = ((int64_t{t.hours} * 60 + t.minutes) * 60 + t.seconds) * 50 + t.frames;
    EXPECT_LE(labelled, instant % (86400 * 50)) << "a tick's timecode is never of a grid instant after its send";
    return labelled == instant % (86400 * 50);
  };
  size_t late_ticks = 0;
  for (const std::map<int64_t, Tick>* ticks : {&a, &b}) {
    for (const auto& [instant, tick] : *ticks) {
      ASSERT_TRUE(tick.timecode.has_value());
      EXPECT_EQ(tick.timecode->rate, (timing::TimecodeRate{50, 1})) << timing::FormatTimecode(*tick.timecode);
      late_ticks += !on_time(instant, tick);
    }
  }
  EXPECT_LE(late_ticks * 10, a.size() + b.size()) << late_ticks << " frames sent more than a period after their tick";
  size_t shared = 0, same_timecode = 0, within = 0;
  int64_t worst = 0;
  for (const auto& [instant, tick] : a) {
    const auto other = b.find(instant);
    if (other == b.end() || !on_time(instant, tick) || !on_time(instant, other->second)) continue;
    ++shared;
    same_timecode += tick.timecode == other->second.timecode;
    const int64_t apart = std::abs(static_cast<int64_t>(tick.pose_time_ns) - static_cast<int64_t>(other->second.pose_time_ns));
    worst = std::max(worst, apart);
    within += apart < 2'000'000;
  }
  EXPECT_GE(shared, 40u) << "grid instants both servers sent a frame at";
  EXPECT_EQ(same_timecode, shared) << "ticks at which the two servers' frames carry the same timecode";
  // The same instant up to the two servers' estimates of the source clock, made from the same frames:
  // within 2 ms at nine ticks in ten. (A sanitizer build on a loaded machine once put one server's
  // estimate 6.8 ms off at a tick, its frames delayed; unaligned clocks differ at every tick, by the
  // 7 ms between the servers' starts.)
  EXPECT_GE(within * 10, shared * 9) << within << " of " << shared << " shared ticks with pose instants within 2 ms";
  std::printf("%zu frames sent more than a period late; %zu shared ticks, %zu with pose instants within 2 ms; they differ by at most %.1f us; frames leave %.1f / %.1f us after the grid (median), %.1f / %.1f at worst\n",
              late_ticks, shared, within, static_cast<double>(worst) / 1e3, static_cast<double>(median[0]) / 1e3, static_cast<double>(median[1]) / 1e3,
              static_cast<double>(worst_late[0]) / 1e3, static_cast<double>(worst_late[1]) / 1e3);
}

}  // namespace
}  // namespace animera
