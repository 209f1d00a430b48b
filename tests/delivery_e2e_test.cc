// SPDX-License-Identifier: MIT
//
// Delivery on the server's clock, end to end over loopback: `animera play`'s player streams a real
// capture at 120 fps; a subscriber asks for `clock 90` and a VMC destination is configured with
// `delivery clock 60`. Frames arrive at the clock's rate, and each pose is the offline retarget of the
// capture interpolated (or, past the newest frame, continued) at the instant the frame is stamped with.
#include <dirent.h>
#include <sched.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <thread>

#include <gtest/gtest.h>

#include "io/bvh.h"
#include "io/formats.h"
#include "kernel/retarget_job.h"
#include "loopback.h"
#include "protocols/native/messages.h"
#include "protocols/osc/osc.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "server/server.h"
#include "server/worker_pool.h"
#include "test_support.h"
#include "timing/rotation_motion.h"
#include "tools/player.h"
#include "tools/recording.h"
#include "tools_support.h"
#include "protocols/registry/output_formats.h"

namespace animera {
namespace {

using namespace std::chrono_literals;
using tools::Capture;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// The server keeps every frame (publish_every_frame), so the timeline it samples holds the capture's
// consecutive frames and the expected pose is a formula over them.
server::ServerConfig EveryFrameConfig() {
  server::ServerConfig config = server::DefaultServerConfig();
  config.publish_every_frame = true;
  return config;
}

tools::PlayReport PlayCapture(const net::Endpoint& to, uint64_t frames) {
  tools::PlayOptions play;
  play.server = to;
  play.stream = "mocap";
  play.fps = 120;
  play.max_frames = frames;
  Result<tools::PlayReport> played = tools::Play(Capture().skeleton, Capture().motion, play);
  EXPECT_TRUE(played.ok()) << played.message();
  return played.ok() ? *played : tools::PlayReport{};
}

TEST(DeliveryEndToEnd, ClockSubscriberGets90HzOfTheOfflineRetargetAtTheStampedInstants) {
  test::RunningServer server(EveryFrameConfig());
  const BvhFile& capture = Capture();
  const std::string path = ::testing::TempDir() + "delivery_e2e_" + std::to_string(::getpid()) + ".rec";
  tools::RecordOptions record;
  record.path = path;
  record.server = server.subscribers();
  record.subscription.stream = "mocap";
  record.subscription.character = "humanik";
  record.subscription.delivery = timing::ClockDelivery(90, 1);
  tools::RunningRecorder recorder(record);
  ASSERT_TRUE(server.WaitForSubscribers(1));  // subscribed (pending) before the source starts
  const tools::PlayReport played = PlayCapture(server.ingress(), 300);
  ASSERT_EQ(played.frames, 300u);
  // 300 frames on one socket would take the loop to recvmmsg's wait (docs/server.md); a clock keeps it
  // in epoll, where its timer wakes it.
  EXPECT_EQ(server.get().fast_path_entries(), 0u);
  std::this_thread::sleep_for(100ms);
  ASSERT_TRUE(recorder.Finish().failure.empty()) << recorder.Finish().failure;

  const Skeleton humanik = LoadCharacter("humanik", SkeletonOnly()).value().skeleton;
  const Retarget rig = BuildRetarget(capture.skeleton, humanik, AutoJointMap(capture.skeleton, humanik)).value();
  const auto offline = [&](size_t f, Vec3& root) {
    std::vector<Quat> out(humanik.size());
    RetargetJob{&rig.table, capture.motion.Frame(f), capture.motion.root_positions[f], out, &root}.Run();
    return out;
  };
  const double period = static_cast<double>(played.period_ns);

  Result<tools::RecordingReader> reader = tools::RecordingReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.message();
  tools::Record r;
  std::vector<double> intervals;
  uint64_t last_send = 0, first_send = 0;
  size_t frames = 0, interpolated = 0, continued = 0;
  int64_t first_index = -1;
  double worst = 0, worst_root = 0;
  while (reader->Next(r) == tools::ReadResult::kRecord) {
    if (native::Inspect(r.payload).kind != native::MessageKind::kTargetFrame) continue;
    const fb::TargetFrame& f = *fb::GetTargetFrame(r.payload.data());
    ++frames;
    if (last_send != 0) intervals.push_back(static_cast<double>(f.server_send_time_ns() - last_send));
    if (first_send == 0) first_send = f.server_send_time_ns();
    last_send = f.server_send_time_ns();
    // Where the stamped instant lies among the capture's frames: the newest frame is sequence s, frame
    // s - 1, captured (the player's deadline) at capture_time_ns.
    const int64_t past = static_cast<int64_t>(f.pose_time_ns()) - static_cast<int64_t>(f.capture_time_ns());
    const size_t newest = f.sequence() - 1;
    if (first_index < 0) first_index = static_cast<int64_t>(newest);
    const double at = static_cast<double>(newest) + static_cast<double>(past) / period;
    const std::span<const Quat> got = native::Rotations(f);
    ASSERT_EQ(got.size(), humanik.size());
    std::vector<Quat> want(humanik.size());
    Vec3 root(0.0f);
    const auto interpolate = [&](double x) {
      const size_t a = static_cast<size_t>(x);
      Vec3 ra(0.0f), rb(0.0f);
      const std::vector<Quat> qa = offline(a, ra), qb = offline(a + 1, rb);
      const double s = x - static_cast<double>(a);
      for (size_t j = 0; j < want.size(); ++j) want[j] = timing::Slerp(qa[j], qb[j], s);
      root = ra + (rb - ra) * static_cast<float>(s);
    };
    const auto error = [&] {
      double e = 0;
      for (size_t j = 0; j < want.size(); ++j) e = std::max(e, AngleBetween(got[j], want[j]));
      return e;
    };
    double frame_worst = 0;
    if (past <= 0) {
      // Before the first frame the subscriber saw as the newest, the server held the oldest frame it had:
      // that one, or the frame before it when it came after the build too (the test cannot tell which).
      const double first = static_cast<double>(first_index);
      interpolate(std::max(at, first));
      frame_worst = error();
      if (at < first && at >= first - 1) {
        const std::vector<Quat> held = want;
        const Vec3 held_root = root;
        interpolate(at);
        if (const double e = error(); e < frame_worst) {
          frame_worst = e;
        } else {
          want = held;
          root = held_root;
        }
      }
      ++interpolated;
    } else {
      Vec3 ra(0.0f), rb(0.0f);
      const std::vector<Quat> qa = offline(newest - 1, ra), qb = offline(newest, rb);
      // Continued past the newest frame at the share of the speed the server carries, for at most its
      // bound; past the bound, held there (still stamped with the instant it stands for).
      const timing::TimelineOptions server_timeline;
      const double continued_for = std::min(static_cast<double>(past), server_timeline.max_extrapolation_frames * period);
      const double s = server_timeline.continuation_gain * continued_for / period;
      for (size_t j = 0; j < want.size(); ++j) want[j] = timing::Continue(qa[j], qb[j], s, server_timeline.max_turn_radians);
      root = rb + (rb - ra) * static_cast<float>(s);
      frame_worst = error();
      ++continued;
    }
    worst = std::max(worst, frame_worst);
    const Vec3 got_root = native::ToVec3(f.root_position());
    worst_root = std::max(worst_root, static_cast<double>(glm::length(got_root - root)));
  }
  std::remove(path.c_str());
  // 300 frames at 120 fps are 2.5 s: about 225 ticks at 90 Hz.
  const double seconds = static_cast<double>(last_send - first_send) * 1e-9;
  std::printf("%zu frames in %.3f s, %zu interpolated, %zu continued past the newest frame; worst joint %.2g rad, root %.2g\n", frames,
              seconds, interpolated, continued, worst, worst_root);
  EXPECT_GT(frames, 200u);
  EXPECT_NEAR(Median(intervals), 1e9 / 90, 200'000);  // the server's clock, not the source's 8.3 ms
  // Never above the clock's rate; below it only by ticks a loaded machine woke too late for (a
  // sanitizer build beside two parallel builds: 86.5 Hz). The source's 120 fps would fail either way.
  EXPECT_LE(static_cast<double>(frames - 1) / seconds, 90.0 * 1.02);
  EXPECT_GE(static_cast<double>(frames - 1) / seconds, 90.0 * 0.9);
  EXPECT_GT(interpolated, frames / 2);
  EXPECT_LT(worst, 1e-6) << "radians, worst joint of any frame, the first included";
  EXPECT_LT(worst_root, 1e-2) << "target units";
}

TEST(DeliveryEndToEnd, VmcDestinationOnA60HzClockStampsEachPosesInstant) {
  test::DatagramCollector receiver;
  server::ServerConfig config = EveryFrameConfig();
  engine::Destination vmc{receiver.endpoint(), "mocap", "unity", {}, FindOutputFormat("vmc").value(), timing::ClockDelivery(60, 1)};
  config.destinations.push_back(vmc);
  test::RunningServer server(config);
  PlayCapture(server.ingress(), 240);
  std::this_thread::sleep_for(100ms);
  const std::vector<test::CollectedDatagram> got = receiver.Wait(1u << 30, 0ms);
  // /VMC/Ext/T: the pose's instant on the server's clock, in seconds since it started.
  std::vector<double> times, arrivals;
  for (const test::CollectedDatagram& d : got) {
    const osc::ReadStatus status = osc::Read(d.bytes, [&](const osc::Message& m, osc::Arguments args) {
      float t = 0;
      if (m.address == "/VMC/Ext/T" && args.NextFloat(t)) {
        times.push_back(t);
        arrivals.push_back(static_cast<double>(d.receive_ns) * 1e-9);
      }
    });
    ASSERT_TRUE(status.ok());
  }
  ASSERT_GT(times.size(), 100u);  // 2 s at 60 Hz: about 120
  std::vector<double> steps, gaps;
  for (size_t i = 1; i < times.size(); ++i) {
    EXPECT_GE(times[i], times[i - 1]) << "frame " << i << ": the instant never goes back";
    steps.push_back(times[i] - times[i - 1]);
    gaps.push_back(arrivals[i] - arrivals[i - 1]);
  }
  // Sent at the clock's rate, not the source's 120 fps (8.3 ms apart). Arrivals are this process's
  // wake-ups, which a loaded machine bunches (a sanitizer build beside two parallel builds: a median
  // of 16.1 ms), so they are held to 2 ms; the instants the poses carry are the exact check.
  EXPECT_NEAR(Median(gaps), 1.0 / 60, 0.002);
  EXPECT_NEAR(Median(steps), 1.0 / 60, 0.0005);  // consecutive poses are one tick apart on the source's timeline
}

// The threads of this process other than `except`, by thread id, with their scheduling policy.
std::vector<std::pair<pid_t, int>> OtherThreadPolicies(pid_t except) {
  std::vector<std::pair<pid_t, int>> threads;
  DIR* dir = opendir("/proc/self/task");
  if (dir == nullptr) return threads;
  while (const dirent* e = readdir(dir)) {
    const pid_t tid = static_cast<pid_t>(std::atoi(e->d_name));
    if (tid > 0 && tid != except) threads.emplace_back(tid, sched_getscheduler(tid));
  }
  closedir(dir);
  return threads;
}

TEST(DeliveryEndToEnd, RealtimePriorityRaisesTheLoopThreadAloneAndRestoresIt) {
  server::ServerConfig config = EveryFrameConfig();
  config.listeners = server::ServerConfig::EphemeralListeners();
  server::ServeOptions options;
  options.handle_signals = false;
  options.summary = false;
  options.realtime_priority = 7;
  Result<std::unique_ptr<server::Server>> started = server::Server::Start(std::move(config), options);
  ASSERT_TRUE(started.ok()) << started.message();
  server::Server& running = **started;
  std::atomic<pid_t> loop_tid{0};
  std::atomic<int> policy_after{-1};
  std::thread loop([&] {
    loop_tid = static_cast<pid_t>(syscall(SYS_gettid));
    running.Run();
    policy_after = sched_getscheduler(0);
  });
  while (loop_tid == 0) std::this_thread::sleep_for(1ms);
  int policy = SCHED_OTHER;
  for (int i = 0; i < 200 && (policy = sched_getscheduler(loop_tid)) != SCHED_FIFO; ++i) std::this_thread::sleep_for(5ms);
  if (policy != SCHED_FIFO) {
    running.Stop();
    loop.join();
    GTEST_SKIP() << "this process may not raise a thread to real-time priority (no CAP_SYS_NICE)";
  }
  sched_param param{};
  ASSERT_EQ(sched_getparam(loop_tid, &param), 0);
  EXPECT_EQ(param.sched_priority, 7);

  // A subscription makes the loop queue a retarget build: the server's workers must not have inherited
  // the loop's policy.
  tools::RecordOptions record;
  record.path = ::testing::TempDir() + "delivery_realtime_" + std::to_string(::getpid()) + ".rec";
  record.server = running.Bound("subscribers")[0];
  record.subscription.stream = "mocap";
  record.subscription.character = "humanik";
  tools::RunningRecorder recorder(record);
  std::this_thread::sleep_for(100ms);
  const tools::PlayReport played = PlayCapture(running.Bound("ingress")[0], 60);
  std::this_thread::sleep_for(100ms);
  const tools::RecordReport& report = recorder.Finish();
  EXPECT_TRUE(report.failure.empty()) << report.failure;
  EXPECT_GT(report.frames, 0u) << "the build ran and frames were sent";
  const std::vector<std::pair<pid_t, int>> others = OtherThreadPolicies(loop_tid);
  EXPECT_GE(others.size(), 1 + server::ServerWorkerThreads()) << "the test's own thread and the server's workers";
  for (const auto& [tid, other_policy] : others) EXPECT_EQ(other_policy, SCHED_OTHER) << "thread " << tid;

  running.Stop();
  loop.join();
  EXPECT_EQ(policy_after, SCHED_OTHER) << "Run gives its thread back as it found it";
  EXPECT_EQ(played.frames, 60u);
  std::remove(record.path.c_str());
}

}  // namespace
}  // namespace animera
