// SPDX-License-Identifier: MIT
//
// The BVH player against a bare UDP receiver: what it sends (the announcement first, then every frame
// of the capture bit for bit, with consecutive sequences and deadline capture times), at what rate,
// and how it keeps going when nobody listens. Timing assertions are loose enough for a shared
// two-core machine; the capture times, being the deadlines, are checked exactly.
#include <poll.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "emulators/emulator.h"
#include "io/bvh.h"
#include "io/formats.h"
#include "base/text_reader.h"
#include "loopback.h"
#include "net/udp_socket.h"
#include "rig/skeleton.h"
#include "test_support.h"
#include "tools/player.h"
#include "tools_support.h"
#include "protocols/native/messages.h"

namespace animera::tools {
namespace {

using namespace std::chrono_literals;
using Datagram = test::CollectedDatagram;
using Collector = test::DatagramCollector;

native::MessageKind Kind(const Datagram& d) {
  const native::Inspection i = native::Inspect(d.bytes);
  return i.drop == DropReason::kNone ? i.kind : native::MessageKind::kUnknown;
}

const fb::SourceFrame& Frame(const Datagram& d) { return *flatbuffers::GetRoot<fb::SourceFrame>(d.bytes.data()); }

// The SourceFrames of `all`, pointing into it.
std::vector<const Datagram*> Frames(const std::vector<Datagram>& all) {
  std::vector<const Datagram*> frames;
  for (const Datagram& d : all) {
    if (Kind(d) == native::MessageKind::kSourceFrame) frames.push_back(&d);
  }
  return frames;
}

uint64_t MedianInterval(const std::vector<const Datagram*>& frames) {
  std::vector<uint64_t> intervals;
  for (size_t i = 1; i < frames.size(); ++i) intervals.push_back(frames[i]->receive_ns - frames[i - 1]->receive_ns);
  std::nth_element(intervals.begin(), intervals.begin() + static_cast<ptrdiff_t>(intervals.size() / 2), intervals.end());
  return intervals[intervals.size() / 2];
}

PlayOptions Options(const Collector& to, uint64_t frames) {
  PlayOptions options;
  options.server = to.endpoint();
  options.stream = "01_01";
  options.max_frames = frames;
  return options;
}

// Checks the rate a run was played at: capture times are the deadlines, exactly one period apart;
// receive times follow them loosely.
void ExpectRate(const std::vector<const Datagram*>& frames, const PlayReport& report, double period_ns) {
  ASSERT_GE(frames.size(), 3u);
  EXPECT_NEAR(static_cast<double>(report.period_ns), period_ns, 1.0);
  for (size_t i = 1; i < frames.size(); ++i) {
    const double step = static_cast<double>(Frame(*frames[i]).capture_time_ns() - Frame(*frames[i - 1]).capture_time_ns());
    ASSERT_NEAR(step, period_ns, 1.0) << "frame " << i;
  }
  EXPECT_NEAR(static_cast<double>(MedianInterval(frames)), period_ns, 0.2 * period_ns);
  const double total = static_cast<double>(frames.back()->receive_ns - frames.front()->receive_ns);
  EXPECT_NEAR(total, period_ns * static_cast<double>(frames.size() - 1), 0.1 * period_ns * static_cast<double>(frames.size() - 1));
  EXPECT_EQ(report.interval_error.histogram().count(), frames.size() - 1);
}

TEST(Player, AnnouncesThenStreamsTheCaptureBitForBit) {
  Collector collector;
  const BvhFile& capture = Capture();
  constexpr uint64_t kFrames = 60;
  Result<PlayReport> report = Play(capture.skeleton, capture.motion, Options(collector, kFrames));
  ASSERT_TRUE(report.ok()) << report.message();
  std::printf("play at 120 fps: %s\n", report->Format().c_str());
  EXPECT_EQ(report->frames, kFrames);
  EXPECT_EQ(report->frames_failed, 0u);
  EXPECT_EQ(report->last_sequence, kFrames);
  EXPECT_FALSE(report->stopped);

  const std::vector<Datagram> all = collector.Wait(kFrames + 1);
  ASSERT_EQ(all.size(), kFrames + 1);
  ASSERT_EQ(Kind(all[0]), native::MessageKind::kSkeletonAnnouncement);
  const auto& announcement = *flatbuffers::GetRoot<fb::SkeletonAnnouncement>(all[0].bytes.data());
  EXPECT_EQ(announcement.stream()->str(), "01_01");
  Result<Skeleton> announced = native::ReadSkeleton(*announcement.skeleton(), "test");
  ASSERT_TRUE(announced.ok()) << announced.message();
  ASSERT_EQ(announced->size(), capture.skeleton.size());
  for (size_t j = 0; j < announced->size(); ++j) EXPECT_EQ((*announced)[j].name, capture.skeleton[j].name);

  const std::vector<const Datagram*> frames = Frames(all);
  ASSERT_EQ(frames.size(), kFrames);
  for (size_t i = 0; i < kFrames; ++i) {
    const fb::SourceFrame& f = Frame(*frames[i]);
    EXPECT_EQ(f.sequence(), i + 1);
    EXPECT_EQ(f.session(), announcement.session());
    EXPECT_EQ(f.stream()->str(), "01_01");
    const std::span<const Quat> sent = native::Rotations(f);
    const std::span<const Quat> want = capture.motion.Frame(i);
    ASSERT_EQ(sent.size(), want.size());
    ASSERT_EQ(std::memcmp(sent.data(), want.data(), want.size_bytes()), 0) << "frame " << i;
    EXPECT_EQ(native::ToVec3(f.root_position()), capture.motion.root_positions[i]);
    EXPECT_GE(f.send_time_ns(), f.capture_time_ns());
  }
  ExpectRate(frames, *report, capture.motion.frame_time * 1e9);
  EXPECT_NE(report->Format().find("interval error p50"), std::string::npos);
}

TEST(Player, FpsAndSpeedChangeTheRate) {
  const BvhFile& capture = Capture();
  struct Case {
    double fps, speed, period_ns;
  };
  for (const Case c : {Case{240, 1, 1e9 / 240}, Case{0, 2, capture.motion.frame_time * 1e9 / 2},
                       Case{0, 0.5, capture.motion.frame_time * 1e9 * 2}}) {
    Collector collector;
    PlayOptions options = Options(collector, c.speed < 1 ? 12 : 30);
    options.fps = c.fps;
    options.speed = c.speed;
    Result<PlayReport> report = Play(capture.skeleton, capture.motion, options);
    ASSERT_TRUE(report.ok()) << report.message();
    std::printf("fps %g speed %g: %s\n", c.fps, c.speed, report->Format().c_str());
    const std::vector<Datagram> all = collector.Wait(options.max_frames + 1);
    const std::vector<const Datagram*> frames = Frames(all);
    ASSERT_EQ(frames.size(), options.max_frames);
    ExpectRate(frames, *report, c.period_ns);
  }
}

TEST(Player, LoopStartsAgainAndTheSequenceContinues) {
  const BvhFile& capture = Capture();
  Motion five = capture.motion;
  five.rotations.resize(5 * five.joint_count);
  five.root_positions.resize(5);
  Collector collector;
  PlayOptions options = Options(collector, 12);
  options.loop = true;
  options.fps = 500;
  Result<PlayReport> report = Play(capture.skeleton, five, options);
  ASSERT_TRUE(report.ok()) << report.message();
  EXPECT_EQ(report->loops, 2u);
  const std::vector<Datagram> all = collector.Wait(13);
  const std::vector<const Datagram*> frames = Frames(all);
  ASSERT_EQ(frames.size(), 12u);
  for (size_t i = 0; i < frames.size(); ++i) {
    const fb::SourceFrame& f = Frame(*frames[i]);
    EXPECT_EQ(f.sequence(), i + 1);
    const std::span<const Quat> want = five.Frame(i % 5);
    ASSERT_EQ(std::memcmp(native::Rotations(f).data(), want.data(), want.size_bytes()), 0) << "frame " << i;
  }
}

TEST(Player, WithoutLoopItStopsAtTheLastFrame) {
  const BvhFile& capture = Capture();
  Motion three = capture.motion;
  three.rotations.resize(3 * three.joint_count);
  three.root_positions.resize(3);
  Collector collector;
  PlayOptions options = Options(collector, 0);
  options.fps = 500;
  Result<PlayReport> report = Play(capture.skeleton, three, options);
  ASSERT_TRUE(report.ok()) << report.message();
  EXPECT_EQ(report->frames, 3u);
  EXPECT_EQ(report->loops, 0u);
}

TEST(Player, AnnouncesAgainPeriodically) {
  const BvhFile& capture = Capture();
  Collector collector;
  PlayOptions options = Options(collector, 40);
  options.fps = 200;
  options.announce_interval_seconds = 0.05;
  Result<PlayReport> report = Play(capture.skeleton, capture.motion, options);
  ASSERT_TRUE(report.ok()) << report.message();
  const std::vector<Datagram> all = collector.Wait(40 + report->announcements);
  std::vector<const Datagram*> announcements;
  for (const Datagram& d : all) {
    if (Kind(d) == native::MessageKind::kSkeletonAnnouncement) announcements.push_back(&d);
  }
  EXPECT_EQ(announcements.size(), report->announcements);
  EXPECT_GE(announcements.size(), 3u);  // at the start, then about every 50 ms of 200
  for (const Datagram* a : announcements) EXPECT_EQ(a->bytes, announcements[0]->bytes);
}

TEST(Player, EveryServerGetsTheSameSourceFrames) {
  Collector first, second, third;
  PlayOptions options = Options(first, 30);
  options.also_to = {second.endpoint(), third.endpoint()};
  options.fps = 300;
  const BvhFile& capture = Capture();
  Result<PlayReport> report = Play(capture.skeleton, capture.motion, options);
  ASSERT_TRUE(report.ok()) << report.message();
  EXPECT_EQ(report->frames, 30u);
  EXPECT_EQ(report->frames_failed, 0u);
  const std::vector<Datagram> all[] = {first.Wait(31), second.Wait(31), third.Wait(31)};
  for (const std::vector<Datagram>& got : all) {
    ASSERT_EQ(got.size(), 31u);
    ASSERT_EQ(Kind(got[0]), native::MessageKind::kSkeletonAnnouncement);
    EXPECT_EQ(got[0].bytes, all[0][0].bytes) << "the same announcement, session and all";
    const std::vector<const Datagram*> frames = Frames(got);
    const std::vector<const Datagram*> reference = Frames(all[0]);
    ASSERT_EQ(frames.size(), 30u);
    for (size_t i = 0; i < frames.size(); ++i) {
      // One source: the same session, sequence, capture time and pose; only the send time is each send's.
      const fb::SourceFrame& f = Frame(*frames[i]);
      const fb::SourceFrame& r = Frame(*reference[i]);
      EXPECT_EQ(f.session(), r.session());
      EXPECT_EQ(f.sequence(), i + 1);
      EXPECT_EQ(f.capture_time_ns(), r.capture_time_ns());
      const std::span<const Quat> sent = native::Rotations(f), want = native::Rotations(r);
      ASSERT_EQ(sent.size(), want.size());
      ASSERT_EQ(std::memcmp(sent.data(), want.data(), want.size_bytes()), 0) << "frame " << i;
    }
  }
  // An emulated system's software sends to one address: several are refused, not quietly cut to one.
  const emulators::EmulatorKind& mocopi = *emulators::FindEmulator("mocopi").value();
  const Skeleton suit = LoadCharacter(std::string(mocopi.character), SkeletonOnly()).value().skeleton;
  std::unique_ptr<emulators::Emulator> emulator = mocopi.make(suit, emulators::Actor{}).value();
  options.emulator = emulator.get();
  Result<PlayReport> emulated = Play(suit, capture.motion, options);
  ASSERT_FALSE(emulated.ok());
  EXPECT_NE(emulated.message().find("an emulated system plays to one server"), std::string::npos) << emulated.message();
}

TEST(Player, RefusedSendsAreCountedAndPlayingGoesOn) {
  net::Endpoint nobody;
  {
    Result<net::UdpSocket> s = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0));
    ASSERT_TRUE(s.ok());
    nobody = s->LocalEndpoint();
  }  // closed: the port now answers with ICMP port unreachable
  PlayOptions options;
  options.server = nobody;
  options.stream = "nobody";
  options.max_frames = 20;
  options.fps = 500;
  const BvhFile& capture = Capture();
  Result<PlayReport> report = Play(capture.skeleton, capture.motion, options);
  ASSERT_TRUE(report.ok()) << report.message();
  EXPECT_EQ(report->frames, 20u);
  EXPECT_EQ(report->last_sequence, 20u);
  EXPECT_GT(report->frames_failed, 0u);
  EXPECT_NE(report->first_failure.find("Connection refused"), std::string::npos) << report->first_failure;
  EXPECT_NE(report->Format().find("send failures"), std::string::npos);
}

TEST(Player, TheStopFlagEndsPlayingPromptly) {
  const BvhFile& capture = Capture();
  Collector collector;
  PlayOptions options = Options(collector, 0);
  options.loop = true;
  options.fps = 100;
  std::atomic<bool> stop{false};
  std::thread stopper([&] {
    std::this_thread::sleep_for(150ms);
    stop = true;
  });
  const auto started = std::chrono::steady_clock::now();
  Result<PlayReport> report = Play(capture.skeleton, capture.motion, options, &stop);
  const auto took = std::chrono::steady_clock::now() - started;
  stopper.join();
  ASSERT_TRUE(report.ok()) << report.message();
  EXPECT_TRUE(report->stopped);
  EXPECT_GE(report->frames, 3u);
  EXPECT_LT(took, 2s);
  EXPECT_NE(report->Format().find("stopped"), std::string::npos);
}

TEST(Player, WaitUntilOrStopSeesTheFlagBeforeAFarDeadline) {
  std::atomic<bool> stop{false};
  std::thread stopper([&] {
    std::this_thread::sleep_for(50ms);
    stop = true;
  });
  uint64_t now = 0;
  const uint64_t start = net::MonotonicNowNs();
  EXPECT_FALSE(WaitUntilOrStop(Pacer(), start + 60'000'000'000ull, &stop, now));
  stopper.join();
  EXPECT_LT(now - start, 1'000'000'000u);
  EXPECT_TRUE(WaitUntilOrStop(Pacer(), start, nullptr, now));
  EXPECT_GE(now, start);
}

TEST(Player, RejectsWhatCannotBePlayed) {
  const BvhFile& capture = Capture();
  PlayOptions options;
  options.server = net::Endpoint::LoopbackV4(9);
  options.stream = "";
  EXPECT_FALSE(Play(capture.skeleton, capture.motion, options).ok());
  options.stream = "x";
  options.speed = 0;
  Result<PlayReport> r = Play(capture.skeleton, capture.motion, options);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("speed must be positive"), std::string::npos);
  options.speed = 1;
  Motion empty = capture.motion;
  empty.rotations.clear();
  empty.root_positions.clear();
  r = Play(capture.skeleton, empty, options);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("no frames"), std::string::npos);
  Motion wrong = capture.motion;
  wrong.joint_count = 3;
  EXPECT_FALSE(Play(capture.skeleton, wrong, options).ok());
}

// A skeleton's name comes from its file, where it may be a megabyte long: the message cuts it.
TEST(Player, AnAnnouncementTooLargeNamesTheSkeletonCut) {
  const BvhFile& capture = Capture();
  const std::string huge(1 << 20, 'n');
  SkeletonBuilder builder(huge);
  for (const Joint& j : capture.skeleton.joints()) builder.Add(j);
  Result<Skeleton> skeleton = builder.Build("huge");
  ASSERT_TRUE(skeleton) << skeleton.message();
  const Collector collector;
  Result<PlayReport> r = Play(*skeleton, capture.motion, Options(collector, 1));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("the announcement of " + QuotedName(huge)), std::string::npos) << r.message().substr(0, 300);
  EXPECT_LT(r.message().size(), 400u);
}

}  // namespace
}  // namespace animera::tools
