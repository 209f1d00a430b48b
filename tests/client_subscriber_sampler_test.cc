// SPDX-License-Identifier: MIT
// The Sampler over a Subscriber fed by a tiny fake server on loopback (client_subscriber_harness.h): the
// received frames sampled on the source's timeline at render time.
#include <chrono>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "client/sampler.h"
#include "client_subscriber_harness.h"

namespace animera::client {
namespace {

using namespace subscriber_harness;

// A frame of joints turning at constant angular velocity, stamped with its capture instant on a source
// clock unrelated to ours (pose_time_ns as a server sends it for latest delivery).
std::vector<uint8_t> BuildMovingFrame(uint64_t sequence, uint64_t capture_ns, const std::vector<Quat>& pose, Vec3 root) {
  flatbuffers::FlatBufferBuilder b;
  const auto name = b.CreateString(kStream);
  std::vector<fb::Quat> q;
  for (const Quat& r : pose) q.emplace_back(r.x, r.y, r.z, r.w);
  const auto rotations = b.CreateVectorOfStructs(q);
  const fb::Vec3 root_position(root.x, root.y, root.z);
  fb::TargetFrameBuilder f(b);
  f.add_stream(name);
  f.add_sequence(sequence);
  f.add_capture_time_ns(capture_ns);
  f.add_rotations(rotations);
  f.add_root_position(&root_position);
  f.add_root_joint(0);
  f.add_retarget_generation(1);
  f.add_source_session(kSession);
  f.add_pose_time_ns(capture_ns);
  b.Finish(f.Finish(), fb::TargetFrameIdentifier());
  const std::span<const uint8_t> bytes = native::Bytes(b);
  return {bytes.begin(), bytes.end()};
}

TEST(Sampler, SamplesTheReceivedFramesOnTheSourceTimelineAtRenderTime) {
  FakeServer server({{milliseconds(0), AckStatus::kOk, "ok"}}, 10000);
  Subscriber s = SubscribeOrDie(server);
  // Joint j turns about axis_j at omega_j rad/s; the root moves at 50 units/s along x.
  const glm::dvec3 axes[3] = {{0, 1, 0}, {1, 0.5, 0}, {0.2, -0.3, 1}};
  const double omega[3] = {2.0, -3.5, 5.0};
  const auto truth = [&](size_t j, double seconds) {
    return FromGlm(glm::angleAxis(omega[j] * seconds, glm::normalize(axes[j])));
  };
  constexpr uint64_t kEpoch = 5'000'000'000'000, kPeriod = 10'000'000;  // a source clock 5000 s away; 100 fps
  std::vector<std::vector<uint8_t>> frames;
  for (uint64_t k = 1; k <= 80; ++k) {
    const double t = static_cast<double>(k * kPeriod) * 1e-9;
    frames.push_back(BuildMovingFrame(k, kEpoch + k * kPeriod, {truth(0, t), truth(1, t), truth(2, t)},
                                      Vec3(static_cast<float>(50 * t), 0, 0)));
  }
  // The render loop is the clock. Continued at full speed past the newest frame, so that a sample taken
  // before its frame came is exact too (the default share of the speed: Timeline tests).
  timing::TimelineOptions full_speed;
  full_speed.continuation_gain = 1;
  Sampler clock(s, timing::ClockDelivery(0, 1), full_speed);
  Sampler latest(s, timing::Delivery{});
  SampledFrame out, newest;
  out.rotations.reserve(3);
  newest.rotations.reserve(3);
  const uint64_t* mine = test::ThisThreadAllocations();
  uint64_t allocations_before = 0, last_pose = 0;
  size_t sampled = 0, interpolated = 0;
  double worst = 0, worst_root = 0;
  const Clock::time_point start = Clock::now();
  for (size_t k = 0; k < frames.size(); ++k) {
    std::this_thread::sleep_until(start + std::chrono::nanoseconds(k * kPeriod));
    server.Send(frames[k]);
    // An engine rendering at about twice the source's rate.
    for (int half : {0, 1}) {
      std::this_thread::sleep_until(start + std::chrono::nanoseconds(k * kPeriod + static_cast<uint64_t>(half) * kPeriod / 2 + 1'000'000));
      if (!clock.Sample(net::MonotonicNowNs(), out) || !latest.Sample(net::MonotonicNowNs(), newest)) continue;
      if (sampled++ == 0) allocations_before = *mine;  // the first Sample sizes the output
      EXPECT_GE(out.pose_time_ns, last_pose) << "sample " << sampled;
      last_pose = out.pose_time_ns;
      EXPECT_LE(out.pose_time_ns, newest.pose_time_ns + 2 * kPeriod);
      interpolated += out.kind == timing::SampleKind::kInterpolated;
      // A held sample stands for its own instant and shows a frame's pose: before the first frame, the
      // first one's; past the continuation's bound (a frame late), the pose at the bound.
      const uint64_t shown = out.kind != timing::SampleKind::kHeld ? out.pose_time_ns
                             : out.pose_time_ns < newest.pose_time_ns ? kEpoch + kPeriod
                                                                      : newest.pose_time_ns + kPeriod;
      const double t = static_cast<double>(static_cast<int64_t>(shown - kEpoch)) * 1e-9;
      for (size_t j = 0; j < 3; ++j) worst = std::max(worst, AngleBetween(out.rotations[j], truth(j, t)));
      worst_root = std::max(worst_root, std::abs(static_cast<double>(out.root_position.x) - 50 * t));
    }
  }
  const uint64_t allocations = *mine - allocations_before;
  EXPECT_GT(sampled, 100u);
  EXPECT_GT(interpolated, sampled / 2) << "most samples fall between two frames";
  EXPECT_LT(worst, 1e-5) << "radians: interpolation and continuation are exact for constant angular velocity";
  EXPECT_LT(worst_root, 1e-3);
  EXPECT_EQ(clock.missed(), 0u);
  EXPECT_EQ(allocations, 0u) << "Sample after the first";
}

}  // namespace
}  // namespace animera::client
