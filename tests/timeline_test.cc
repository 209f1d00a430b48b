// SPDX-License-Identifier: MIT
//
// `view`'s timeline without a browser: the page's commands read strictly (viewer/player_commands.h),
// the channel between the viewer and the player (base/player_control.h), the playhead's rules
// (tools/playhead.h), and the player driven through the channel against a bare UDP receiver: after a
// seek to N every frame it sends is the capture's frame N bit for bit, paused it goes on sending the
// held frame at its rate, and a loop range wraps.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "base/player_control.h"
#include "loopback.h"
#include "protocols/native/messages.h"
#include "tools/player.h"
#include "tools/playhead.h"
#include "tools/recorded_clip.h"
#include "tools_support.h"
#include "viewer/player_commands.h"

namespace animera {
namespace {

using namespace std::chrono_literals;
using Kind = PlayerCommand::Kind;

PlayerCommand Command(Kind kind, int64_t frame = 0, int64_t last = 0, double speed = 1) { return {kind, frame, last, speed}; }

// --- Commands -------------------------------------------------------------------------------------

TEST(PlayerCommands, ReadsEachCommand) {
  struct Case {
    const char* text;
    PlayerCommand want;
  };
  const Case cases[] = {
      {R"({"command":"play"})", Command(Kind::kPlay)},
      {R"({"command":"pause"})", Command(Kind::kPause)},
      {R"({"command":"seek","frame":0})", Command(Kind::kSeek, 0)},
      {R"({"command":"seek","frame":2750})", Command(Kind::kSeek, 2750)},
      {R"( { "frame" : 7 , "command" : "seek" } )", Command(Kind::kSeek, 7)},
      {R"({"command":"step","by":1})", Command(Kind::kStep, 1)},
      {R"({"command":"step","by":-1})", Command(Kind::kStep, -1)},
      {R"({"command":"speed","speed":0.25})", Command(Kind::kSpeed, 0, 0, 0.25)},
      {R"({"command":"speed","speed":4})", Command(Kind::kSpeed, 0, 0, 4)},
      {R"({"command":"loop","first":10,"last":20})", Command(Kind::kLoop, 10, 20)},
      {R"({"command":"loop","first":5,"last":5})", Command(Kind::kLoop, 5, 5)},
  };
  for (const Case& c : cases) {
    const Result<PlayerCommand> got = viewer::ParsePlayerCommand(c.text);
    ASSERT_TRUE(got.ok()) << c.text << ": " << got.message();
    EXPECT_EQ(got->kind, c.want.kind) << c.text;
    EXPECT_EQ(got->frame, c.want.frame) << c.text;
    EXPECT_EQ(got->last, c.want.last) << c.text;
    EXPECT_EQ(got->speed, c.want.speed) << c.text;
  }
}

TEST(PlayerCommands, RefusesAnythingElseWithTheReason) {
  const std::string long_one = R"({"command":"seek","frame":1)" + std::string(300, ' ') + "}";
  struct Case {
    std::string text;
    const char* reason;  // a part of the message
  };
  const Case cases[] = {
      {"", "not JSON"},
      {"{\"command\":\"play\"", "not JSON"},
      {"[\"play\"]", "not an object"},
      {"\"play\"", "not an object"},
      {"{}", "not an object"},
      {R"({"command":1})", "not an object"},
      {R"({"command":"rewind"})", "unknown command"},
      {R"({"command":"Play"})", "unknown command"},
      {R"({"command":"play","frame":1})", "no other key"},
      {R"({"command":"seek"})", "\"seek\" takes"},
      {R"({"command":"seek","frame":-1})", "\"seek\" takes"},
      {R"({"command":"seek","frame":1.5})", "\"seek\" takes"},
      {R"({"command":"seek","frame":3.0})", "\"seek\" takes"},
      {R"({"command":"seek","frame":"3"})", "\"seek\" takes"},
      {R"({"command":"seek","frame":18446744073709551615})", "\"seek\" takes"},
      {R"({"command":"seek","frame":1,"at":2})", "\"seek\" takes"},
      {R"({"command":"step","by":2})", "\"step\" takes"},
      {R"({"command":"step","by":0})", "\"step\" takes"},
      {R"({"command":"step","by":1.0})", "\"step\" takes"},
      {R"({"command":"step"})", "\"step\" takes"},
      {R"({"command":"speed","speed":0})", "\"speed\" takes"},
      {R"({"command":"speed","speed":-1})", "\"speed\" takes"},
      {R"({"command":"speed","speed":17})", "\"speed\" takes"},
      {R"({"command":"speed","speed":"fast"})", "\"speed\" takes"},
      {R"({"command":"loop","first":5,"last":4})", "\"loop\" takes"},
      {R"({"command":"loop","first":5})", "\"loop\" takes"},
      {R"({"command":"loop","first":-1,"last":4})", "\"loop\" takes"},
      {long_one, "more than 256"},
  };
  for (const Case& c : cases) {
    const Result<PlayerCommand> got = viewer::ParsePlayerCommand(c.text);
    ASSERT_FALSE(got.ok()) << c.text;
    EXPECT_NE(got.message().find(c.reason), std::string::npos) << c.text << ": " << got.message();
  }
}

TEST(PlayerCommands, PositionIsNullUntilPlayedThenSaysWhereItIs) {
  EXPECT_EQ(viewer::PlayerJson({}), "null");
  const PlayerPosition p{.frame = 12, .frames = 100, .loop_first = 10, .loop_last = 20, .speed = 0.5, .playing = 0};
  EXPECT_EQ(viewer::PlayerJson(p), R"({"frame":12,"frames":100,"loop":[10,20],"playing":false,"speed":0.5})");
}

// --- The channel ----------------------------------------------------------------------------------

TEST(PlayerControl, CommandsArriveInOrderAndAFullRingRefusesWithoutWaiting) {
  PlayerControl control;
  PlayerCommand got;
  EXPECT_FALSE(control.Receive(got));
  for (size_t i = 0; i < PlayerControl::kCommands; ++i) ASSERT_TRUE(control.Send(Command(Kind::kSeek, static_cast<int64_t>(i))));
  EXPECT_FALSE(control.Send(Command(Kind::kPause)));
  for (size_t i = 0; i < PlayerControl::kCommands; ++i) {
    ASSERT_TRUE(control.Receive(got));
    EXPECT_EQ(got.kind, Kind::kSeek);
    EXPECT_EQ(got.frame, static_cast<int64_t>(i));
  }
  EXPECT_FALSE(control.Receive(got));
  EXPECT_TRUE(control.Send(Command(Kind::kPause)));
}

TEST(PlayerControl, PositionIsTheOnePublishedLast) {
  PlayerControl control;
  PlayerPosition p{.frame = 7, .frames = 7};
  ASSERT_TRUE(control.Read(p));
  EXPECT_EQ(p.frames, 0u) << "none published yet";
  control.Publish({.frame = 3, .frames = 9, .loop_first = 1, .loop_last = 8, .speed = 2, .playing = 1});
  control.Publish({.frame = 4, .frames = 9, .loop_first = 2, .loop_last = 7, .speed = 0.5, .playing = 0});
  ASSERT_TRUE(control.Read(p));
  EXPECT_EQ(p.frame, 4u);
  EXPECT_EQ(p.frames, 9u);
  EXPECT_EQ(p.loop_first, 2u);
  EXPECT_EQ(p.loop_last, 7u);
  EXPECT_EQ(p.speed, 0.5);
  EXPECT_EQ(p.playing, 0u);
}

}  // namespace
struct PlayerControlTestAccess {
  static Seqlock& Position(PlayerControl& c) { return c.position_; }
};
namespace {

// A player's thread descheduled in the middle of a write (an overloaded machine: the viewer hid its
// timeline for a frame when this read made up "no player"): the reader keeps what it had.
TEST(PlayerControl, AReadAWriteKeepsOverlappingLeavesThePositionAsItWas) {
  PlayerControl control;
  control.Publish({.frame = 3, .frames = 9, .loop_first = 0, .loop_last = 8, .speed = 1, .playing = 1});
  PlayerPosition p;
  ASSERT_TRUE(control.Read(p));
  PlayerControlTestAccess::Position(control).BeginWrite();
  EXPECT_FALSE(control.Read(p));
  EXPECT_EQ(p.frames, 9u) << "what it had, not a position of no player";
  EXPECT_EQ(p.frame, 3u);
  PlayerControlTestAccess::Position(control).EndWrite();
  EXPECT_TRUE(control.Read(p));
}

// --- The playhead ---------------------------------------------------------------------------------

std::vector<size_t> NextFrames(tools::Playhead& playhead, size_t n) {
  std::vector<size_t> frames;
  for (size_t i = 0; i < n; ++i) frames.push_back(playhead.Next());
  return frames;
}

TEST(Playhead, PlaysEveryFrameAndWrapsToTheFirst) {
  tools::Playhead playhead(4);
  bool wrapped = false;
  std::vector<size_t> frames;
  std::vector<bool> wraps;
  for (int i = 0; i < 9; ++i) {
    frames.push_back(playhead.Next(&wrapped));
    wraps.push_back(wrapped);
  }
  EXPECT_EQ(frames, (std::vector<size_t>{0, 1, 2, 3, 0, 1, 2, 3, 0}));
  EXPECT_EQ(wraps, (std::vector<bool>{false, false, false, true, false, false, false, true, false}));
}

TEST(Playhead, PausedItHoldsTheFrameAndSeeksExactly) {
  tools::Playhead playhead(100);
  (void)NextFrames(playhead, 5);
  playhead.Apply(Command(Kind::kPause));
  EXPECT_EQ(NextFrames(playhead, 4), (std::vector<size_t>{5, 5, 5, 5}));
  EXPECT_EQ(playhead.Position().playing, 0u);
  for (int64_t n : {0, 37, 99, 64}) {
    playhead.Apply(Command(Kind::kSeek, n));
    EXPECT_EQ(NextFrames(playhead, 3), (std::vector<size_t>(3, static_cast<size_t>(n))));
    EXPECT_EQ(playhead.Position().frame, static_cast<uint64_t>(n));
  }
  playhead.Apply(Command(Kind::kSeek, 1000));  // past the end: the last frame
  EXPECT_EQ(playhead.Next(), 99u);
  playhead.Apply(Command(Kind::kPlay));
  EXPECT_EQ(NextFrames(playhead, 3), (std::vector<size_t>{99, 0, 1}));
}

TEST(Playhead, StepsFromTheFrameShownAndPauses) {
  tools::Playhead playhead(10);
  (void)NextFrames(playhead, 3);  // 0, 1, 2 shown; 3 due
  playhead.Apply(Command(Kind::kStep, 1));
  EXPECT_EQ(NextFrames(playhead, 2), (std::vector<size_t>{3, 3}));
  playhead.Apply(Command(Kind::kStep, -1));
  EXPECT_EQ(playhead.Next(), 2u);
  playhead.Apply(Command(Kind::kSeek, 0));
  EXPECT_EQ(playhead.Next(), 0u);
  playhead.Apply(Command(Kind::kStep, -1));  // before the first: the last
  EXPECT_EQ(playhead.Next(), 9u);
  playhead.Apply(Command(Kind::kStep, 1));
  EXPECT_EQ(playhead.Next(), 0u);
}

TEST(Playhead, ALoopRangeWrapsAndHoldsSeeksAndStepsWithinIt) {
  tools::Playhead playhead(100);
  playhead.Apply(Command(Kind::kLoop, 10, 13));
  EXPECT_EQ(NextFrames(playhead, 10), (std::vector<size_t>{10, 11, 12, 13, 10, 11, 12, 13, 10, 11}));
  EXPECT_EQ(playhead.Position().loop_first, 10u);
  EXPECT_EQ(playhead.Position().loop_last, 13u);
  playhead.Apply(Command(Kind::kSeek, 50));
  EXPECT_EQ(playhead.Next(), 13u);
  playhead.Apply(Command(Kind::kStep, 1));
  EXPECT_EQ(playhead.Next(), 10u);
  playhead.Apply(Command(Kind::kLoop, 90, 500));  // the end clamped to the clip's last frame
  EXPECT_EQ(playhead.Next(), 90u);
  EXPECT_EQ(playhead.Position().loop_last, 99u);
  playhead.Apply(Command(Kind::kLoop, 200, 300));  // wholly past the end: the last frame alone
  EXPECT_EQ(playhead.Position().loop_first, 99u);
}

TEST(Playhead, SpeedSkipsOrRepeatsFrames) {
  tools::Playhead playhead(10);
  playhead.Apply(Command(Kind::kSpeed, 0, 0, 2));
  EXPECT_EQ(NextFrames(playhead, 6), (std::vector<size_t>{0, 2, 4, 6, 8, 0}));
  playhead.Apply(Command(Kind::kSpeed, 0, 0, 0.5));
  playhead.Apply(Command(Kind::kSeek, 4));
  EXPECT_EQ(NextFrames(playhead, 5), (std::vector<size_t>{4, 4, 5, 5, 6}));
  EXPECT_EQ(playhead.Position().speed, 0.5);
  playhead.Apply(Command(Kind::kSpeed, 0, 0, 3));
  playhead.Apply(Command(Kind::kSeek, 8));  // 8, then 11 wraps to 1
  EXPECT_EQ(NextFrames(playhead, 2), (std::vector<size_t>{8, 1}));
}

// What the player's frame loop does with the channel, each frame: take the commands, apply them, pick
// the frame, publish the position. None of it allocates (the viewer's side neither, but for parsing).
TEST(Playhead, TheChannelAndThePlayheadAllocateNothing) {
  PlayerControl control;
  tools::Playhead playhead(2752);
  const uint64_t before = test::Allocations();
  size_t sum = 0;
  for (int64_t i = 0; i < 1000; ++i) {
    (void)control.Send(Command(i % 3 == 0 ? Kind::kSeek : Kind::kStep, i % 3 == 0 ? i : 1));
    if (i % 100 == 0) (void)control.Send(Command(Kind::kLoop, i, i + 50));
    for (PlayerCommand c; control.Receive(c);) playhead.Apply(c);
    sum += playhead.Next();
    control.Publish(playhead.Position());
    PlayerPosition p;
    if (control.Read(p)) sum += p.frame;
  }
  EXPECT_EQ(test::Allocations() - before, 0u);
  EXPECT_GT(sum, 0u);
}

// --- The player driven through the channel ---------------------------------------------------------

// The position the player published last, read whole (a test may wait out a write in progress).
PlayerPosition Latest(const PlayerControl& control) {
  PlayerPosition p;
  while (!control.Read(p)) std::this_thread::yield();
  return p;
}

// The capture played at 200 frames a second to a bare receiver, driven by `control`, until destroyed.
struct DrivenPlayer {
  test::DatagramCollector collector;
  PlayerControl control;
  std::atomic<bool> stop{false};
  std::thread thread;
  Result<tools::PlayReport> report = MakeError("not run");

  DrivenPlayer() {
    thread = std::thread([this] {
      tools::PlayOptions options;
      options.server = collector.endpoint();
      options.stream = "01_01";
      options.fps = 200;
      options.control = &control;
      report = tools::Play(tools::Capture().skeleton, tools::Capture().motion, options, &stop);
    });
  }
  ~DrivenPlayer() {
    stop = true;
    thread.join();
  }

  // Waits until the player says it sent `frame` (paused or not, as `playing`).
  bool WaitFor(uint64_t frame, bool playing) {
    for (auto until = std::chrono::steady_clock::now() + 3s; std::chrono::steady_clock::now() < until; std::this_thread::sleep_for(1ms)) {
      const PlayerPosition p = Latest(control);
      if (p.frames != 0 && p.frame == frame && (p.playing != 0) == playing) return true;
    }
    return false;
  }
  // The rotations of the source frames that arrive over the next `wait` (after those in flight).
  std::vector<std::vector<Quat>> FramesOver(std::chrono::milliseconds wait) {
    std::this_thread::sleep_for(30ms);
    const size_t before = collector.Wait(0, 0ms).size();
    std::this_thread::sleep_for(wait);
    const std::vector<test::CollectedDatagram> all = collector.Wait(0, 0ms);
    std::vector<std::vector<Quat>> frames;
    for (size_t i = before; i < all.size(); ++i) {
      const native::Inspection inspection = native::Inspect(all[i].bytes);
      if (inspection.drop != DropReason::kNone || inspection.kind != native::MessageKind::kSourceFrame) continue;
      const std::span<const Quat> q = native::Rotations(*flatbuffers::GetRoot<fb::SourceFrame>(all[i].bytes.data()));
      frames.emplace_back(q.begin(), q.end());
    }
    return frames;
  }
};

bool SameBits(const std::vector<Quat>& sent, std::span<const Quat> want) {
  return sent.size() == want.size() && std::memcmp(sent.data(), want.data(), want.size_bytes()) == 0;
}

TEST(DrivenPlayer, PausedItSendsTheHeldFrameAtItsRateAndASeekSendsExactlyThatFrame) {
  DrivenPlayer player;
  const Motion& motion = tools::Capture().motion;
  ASSERT_TRUE(player.WaitFor(20, true));
  ASSERT_TRUE(player.control.Send(Command(Kind::kPause)));
  for (int tries = 0; Latest(player.control).playing != 0 && tries < 1000; ++tries) std::this_thread::sleep_for(1ms);
  const uint64_t held = Latest(player.control).frame;
  std::vector<std::vector<Quat>> frames = player.FramesOver(200ms);
  EXPECT_GE(frames.size(), 20u) << "paused, the player stopped sending";  // 40 due at 200 a second
  for (const auto& f : frames) ASSERT_TRUE(SameBits(f, motion.Frame(held))) << "held frame " << held;

  for (uint64_t n : {0ul, 1234ul, motion.frame_count() - 1, 77ul}) {
    ASSERT_TRUE(player.control.Send(Command(Kind::kSeek, static_cast<int64_t>(n))));
    ASSERT_TRUE(player.WaitFor(n, false)) << "seek " << n;
    frames = player.FramesOver(50ms);
    ASSERT_GE(frames.size(), 3u);
    for (const auto& f : frames) ASSERT_TRUE(SameBits(f, motion.Frame(n))) << "seek " << n;
  }
  ASSERT_TRUE(player.control.Send(Command(Kind::kStep, 1)));
  ASSERT_TRUE(player.WaitFor(78, false));
  frames = player.FramesOver(50ms);
  ASSERT_FALSE(frames.empty());
  for (const auto& f : frames) ASSERT_TRUE(SameBits(f, motion.Frame(78)));
}

TEST(DrivenPlayer, PlaysALoopRangeOverAndOver) {
  DrivenPlayer player;
  const Motion& motion = tools::Capture().motion;
  ASSERT_TRUE(player.WaitFor(5, true));
  ASSERT_TRUE(player.control.Send(Command(Kind::kLoop, 100, 104)));
  ASSERT_TRUE(player.WaitFor(104, true));
  const std::vector<std::vector<Quat>> frames = player.FramesOver(200ms);
  ASSERT_GE(frames.size(), 20u);
  // Which frame of the range each was, by its bits; each follows the one before, 104 by 100.
  std::vector<size_t> shown;
  for (const auto& f : frames) {
    size_t n = 100;
    while (n <= 104 && !SameBits(f, motion.Frame(n))) ++n;
    ASSERT_LE(n, 104u) << "a frame outside the loop range";
    shown.push_back(n);
  }
  for (size_t i = 1; i < shown.size(); ++i) EXPECT_EQ(shown[i], shown[i - 1] == 104 ? 100 : shown[i - 1] + 1) << i;
  EXPECT_GE(Latest(player.control).loop_first, 100u);
}

// --- A recording as a clip ---------------------------------------------------------------------------

// `streams` played one after the other into a listening recorder: the recording `view` is given.
std::string RecordPlayed(const std::string& name, std::vector<std::string> streams, uint64_t frames) {
  const std::string path = ::testing::TempDir() + "/animera_timeline_" + name;
  tools::RecordOptions record;
  record.path = path;
  record.listen = net::Endpoint::LoopbackV4(0);
  tools::RunningRecorder recorder(record);
  for (const std::string& stream : streams) {
    tools::PlayOptions play;
    play.server = recorder.endpoint();
    play.stream = stream;
    play.fps = 240;
    play.max_frames = frames;
    EXPECT_TRUE(tools::Play(tools::Capture().skeleton, tools::Capture().motion, play).ok());
  }
  std::this_thread::sleep_for(100ms);
  recorder.Finish();
  return path;
}

TEST(RecordedClip, ARecordedStreamIsItsFramesInOrderBitForBit) {
  const std::string path = RecordPlayed("clip.rec", {"walk"}, 90);
  const Result<tools::RecordedClip> clip = tools::LoadRecordedClip(path);
  ASSERT_TRUE(clip.ok()) << clip.message();
  const BvhFile& capture = tools::Capture();
  EXPECT_EQ(clip->stream, "walk");
  ASSERT_EQ(clip->skeleton.size(), capture.skeleton.size());
  for (size_t j = 0; j < clip->skeleton.size(); ++j) EXPECT_EQ(clip->skeleton[j].name, capture.skeleton[j].name);
  ASSERT_EQ(clip->motion.frame_count(), 90u);
  for (size_t f = 0; f < 90; ++f) {
    ASSERT_TRUE(std::memcmp(clip->motion.Frame(f).data(), capture.motion.Frame(f).data(), capture.motion.Frame(f).size_bytes()) == 0) << f;
    EXPECT_EQ(clip->motion.root_positions[f], capture.motion.root_positions[f]) << f;
  }
  EXPECT_NEAR(clip->motion.frame_time, 1.0 / 240, 0.5 / 240);  // the arrivals' median interval
  std::remove(path.c_str());
}

TEST(RecordedClip, TwoStreamsAreForReplayNotAClip) {
  const std::string path = RecordPlayed("two.rec", {"walk", "run"}, 10);
  const Result<tools::RecordedClip> clip = tools::LoadRecordedClip(path);
  ASSERT_FALSE(clip.ok());
  EXPECT_NE(clip.message().find("more than one stream (walk, run)"), std::string::npos) << clip.message();
  EXPECT_NE(clip.message().find(path), std::string::npos) << clip.message();
  std::remove(path.c_str());
}

}  // namespace
}  // namespace animera
