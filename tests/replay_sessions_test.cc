// SPDX-License-Identifier: MIT
//
// Replay gives each pass new source sessions (tools/replay_sessions.h): the rewriter case by case
// (session present: 8 bytes replaced, nothing else; absent: rebuilt with the same content; anything else
// untouched; no allocation per frame), then a `record --listen` recording of the player replayed into a
// running server, where two exact passes show the second one dropped as stale and two ordinary passes
// are both accepted, and into a bare socket, where `exact` sends the recorded bytes.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "io/bvh.h"
#include "loopback.h"
#include "protocols/native/messages.h"
#include "test_skeletons.h"
#include "test_support.h"
#include "tools/player.h"
#include "tools/recorder.h"
#include "tools/recording.h"
#include "tools/replay_sessions.h"
#include "tools/replayer.h"
#include "tools_support.h"

namespace animera::tools {
namespace {

using namespace std::chrono_literals;
using Buffer = std::vector<uint8_t>;

Buffer Copy(std::span<const uint8_t> bytes) { return Buffer(bytes.begin(), bytes.end()); }
Buffer Copy(const flatbuffers::FlatBufferBuilder& builder) { return Copy(native::Bytes(builder)); }

std::vector<Quat> SomeRotations(size_t n) {
  std::vector<Quat> q;
  for (size_t i = 0; i < n; ++i) {
    const float x = 0.01f * static_cast<float>(i % 50), y = 0.2f, z = -0.3f;
    const float w = std::sqrt(1.0f - x * x - y * y - z * z);
    q.push_back(Quat{x, y, z, w});
  }
  return q;
}

Buffer Frame(uint64_t session, uint64_t sequence, size_t joints = 3) {
  flatbuffers::FlatBufferBuilder builder;
  native::SourceFrameFields fields;
  fields.stream = "walk";
  fields.sequence = sequence;
  fields.session = session;
  fields.capture_time_ns = 1'000'000 + sequence;
  fields.send_time_ns = 2'000'000 + sequence;
  fields.root_position = Vec3(1.0f, 2.0f, 3.0f);
  native::BuildSourceFrame(builder, fields, SomeRotations(joints));
  return Copy(builder);
}

const Skeleton& Three() {
  static const Skeleton s = test::BuildNamed({{"Hips", ""}, {"Spine", "Hips"}, {"Head", "Spine"}}, "three");
  return s;
}

Buffer Announcement(uint64_t session) {
  flatbuffers::FlatBufferBuilder builder;
  native::BuildSkeletonAnnouncement(builder, "walk", session, Three());
  return Copy(builder);
}

const fb::SourceFrame& AsFrame(std::span<const uint8_t> bytes) {
  EXPECT_EQ(native::Inspect(bytes).kind, native::MessageKind::kSourceFrame);
  EXPECT_EQ(native::Inspect(bytes).drop, DropReason::kNone);
  return *flatbuffers::GetRoot<fb::SourceFrame>(bytes.data());
}

const fb::SkeletonAnnouncement& AsAnnouncement(std::span<const uint8_t> bytes) {
  EXPECT_EQ(native::Inspect(bytes).kind, native::MessageKind::kSkeletonAnnouncement);
  EXPECT_EQ(native::Inspect(bytes).drop, DropReason::kNone);
  return *flatbuffers::GetRoot<fb::SkeletonAnnouncement>(bytes.data());
}

// The positions where two equally long buffers differ.
std::vector<size_t> Differences(std::span<const uint8_t> a, std::span<const uint8_t> b) {
  std::vector<size_t> at;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
    if (a[i] != b[i]) at.push_back(i);
  }
  return at;
}

TEST(ReplaySessions, APresentSessionIsReplacedAndNothingElse) {
  SessionRewriter rewriter;
  rewriter.StartPass(0x5eed);
  for (const Buffer& recorded : {Frame(0x1234'5678'9abc'def0, 7), Announcement(0x1234'5678'9abc'def0)}) {
    const Buffer sent = Copy(rewriter.Rewrite(recorded));
    ASSERT_EQ(sent.size(), recorded.size());
    const std::vector<size_t> changed = Differences(recorded, sent);
    ASSERT_FALSE(changed.empty());
    EXPECT_LE(changed.back() - changed.front(), 7u) << "only the session's 8 bytes";
    const uint64_t session = native::Inspect(sent).kind == native::MessageKind::kSourceFrame
                                 ? AsFrame(sent).session()
                                 : AsAnnouncement(sent).session();
    EXPECT_EQ(session, rewriter.Map(0x1234'5678'9abc'def0));
    EXPECT_NE(session, 0x1234'5678'9abc'def0u);
  }
  EXPECT_EQ(AsFrame(rewriter.Rewrite(Frame(0x1234'5678'9abc'def0, 7))).sequence(), 7u);
  EXPECT_EQ(rewriter.overwritten(), 3u);
  EXPECT_EQ(rewriter.rebuilt(), 0u);
}

TEST(ReplaySessions, AnAbsentSessionIsRebuiltWithTheSameContent) {
  SessionRewriter rewriter;
  rewriter.StartPass(42);
  const Buffer recorded = Frame(0, 9, 5);  // session 0 is the default: the builder leaves it out
  ASSERT_FALSE(flatbuffers::GetRoot<flatbuffers::Table>(recorded.data())->CheckField(fb::SourceFrame::VT_SESSION));
  const Buffer sent = Copy(rewriter.Rewrite(recorded));
  const fb::SourceFrame& in = AsFrame(recorded);
  const fb::SourceFrame& out = AsFrame(sent);
  EXPECT_EQ(out.session(), rewriter.Map(0));
  EXPECT_NE(out.session(), 0u);
  EXPECT_EQ(out.stream()->str(), "walk");
  EXPECT_EQ(out.sequence(), in.sequence());
  EXPECT_EQ(out.capture_time_ns(), in.capture_time_ns());
  EXPECT_EQ(out.send_time_ns(), in.send_time_ns());
  EXPECT_EQ(native::ToVec3(out.root_position()), native::ToVec3(in.root_position()));
  const std::span<const Quat> a = native::Rotations(in), b = native::Rotations(out);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]) << i;

  const Buffer announced = Copy(rewriter.Rewrite(Announcement(0)));
  const fb::SkeletonAnnouncement& announcement = AsAnnouncement(announced);
  EXPECT_EQ(announcement.session(), rewriter.Map(0));
  EXPECT_EQ(announcement.stream()->str(), "walk");
  Result<Skeleton> skeleton = native::ReadSkeleton(*announcement.skeleton(), "test");
  ASSERT_TRUE(skeleton.ok()) << skeleton.message();
  EXPECT_EQ(*skeleton, Three());
  EXPECT_EQ(rewriter.rebuilt(), 2u);
  EXPECT_EQ(rewriter.overwritten(), 0u);
}

TEST(ReplaySessions, SessionsMapOneToOneWithinAPassAndAnewInTheNext) {
  SessionRewriter rewriter;
  rewriter.StartPass(NewPassKey(0));
  const uint64_t a = rewriter.Map(111), b = rewriter.Map(222);
  EXPECT_NE(a, b) << "a source that restarted in the recording still restarts";
  EXPECT_EQ(rewriter.Map(111), a);
  // The frame and the announcement of one recorded session agree.
  EXPECT_EQ(AsFrame(rewriter.Rewrite(Frame(111, 1))).session(), AsAnnouncement(rewriter.Rewrite(Announcement(111))).session());
  std::set<uint64_t> seen{a, b};
  uint64_t key = 0;
  for (int pass = 0; pass < 100; ++pass) {
    key = NewPassKey(key);
    rewriter.StartPass(key);
    EXPECT_TRUE(seen.insert(rewriter.Map(111)).second) << "pass " << pass;
    EXPECT_TRUE(seen.insert(rewriter.Map(222)).second) << "pass " << pass;
  }
}

TEST(ReplaySessions, OtherDatagramsGoOutAsRecorded) {
  SessionRewriter rewriter;
  rewriter.StartPass(7);
  flatbuffers::FlatBufferBuilder builder;
  SubscriptionRequest request;
  request.stream = "walk";
  request.character = "humanik";
  request.request_id = 5;
  native::BuildSubscription(builder, request);
  const Buffer subscription = Copy(builder);
  native::BuildStatsRequest(builder, 9);
  const Buffer stats = Copy(builder);
  Buffer truncated = Frame(1234, 1);
  truncated.resize(truncated.size() - 8);  // says SourceFrame, does not verify
  const std::string osc_text = std::string("#bundle\0", 8) + std::string(8, '\0');
  const Buffer osc(osc_text.begin(), osc_text.end());
  for (const Buffer* d : std::initializer_list<const Buffer*>{&subscription, &stats, &truncated, &osc}) {
    const std::span<const uint8_t> out = rewriter.Rewrite(*d);
    EXPECT_EQ(out.data(), d->data());
    EXPECT_EQ(out.size(), d->size());
  }
  EXPECT_EQ(rewriter.overwritten() + rewriter.rebuilt() + rewriter.kept(), 0u);
}

TEST(ReplaySessions, RewritingFramesAllocatesNothing) {
  SessionRewriter rewriter;
  rewriter.StartPass(3);
  const Buffer present = Frame(99, 1, 150), absent = Frame(0, 2, 150);
  (void)rewriter.Rewrite(present);
  (void)rewriter.Rewrite(absent);
  const uint64_t before = test::Allocations();
  uint64_t sessions = 0;
  for (int i = 0; i < 1000; ++i) {
    sessions += AsFrame(rewriter.Rewrite(present)).session();
    sessions += AsFrame(rewriter.Rewrite(absent)).session();
  }
  EXPECT_EQ(test::Allocations() - before, 0u);
  EXPECT_NE(sessions, 0u);
}

// --- Through sockets --------------------------------------------------------------------------------

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "replay_sessions_" + std::to_string(::getpid()) + "_" + name;
}

constexpr uint64_t kFrames = 40;

// A temporary file, removed at exit.
struct TempFile {
  std::string path;
  ~TempFile() { std::remove(path.c_str()); }
};

// `animera record --listen` of `animera play` of 40 frames of 01_01: the announcement and 40 frames.
const std::string& SourceRecording() {
  static const TempFile file{[] {
    const std::string p = TempPath("source.rec");
    Result<BvhFile> capture = LoadBvh(test::Capture("01_01.bvh"));
    EXPECT_TRUE(capture.ok()) << capture.message();
    RecordOptions record;
    record.path = p;
    record.listen = net::Endpoint::LoopbackV4(0);
    RunningRecorder recorder(record);
    PlayOptions play;
    play.server = recorder.endpoint();
    play.stream = "walk";
    play.fps = 300;
    play.max_frames = kFrames;
    Result<PlayReport> played = Play(capture->skeleton, capture->motion, play);
    EXPECT_TRUE(played.ok()) << played.message();
    std::this_thread::sleep_for(100ms);
    const RecordReport& recorded = recorder.Finish();
    EXPECT_EQ(recorded.records, kFrames + 1);
    return p;
  }()};
  return file.path;
}

std::vector<Buffer> Recorded(const std::string& path) {
  std::vector<Buffer> out;
  Result<RecordingReader> reader = RecordingReader::Open(path);
  EXPECT_TRUE(reader.ok()) << reader.message();
  for (Record r; reader->Next(r) == ReadResult::kRecord;) out.push_back(Copy(r.payload));
  return out;
}

uint64_t Dropped(const StatsInfo& stats, const std::string& reason) {
  for (const auto& [name, count] : stats.drops) {
    if (name == reason) return count;
  }
  return 0;
}

// Frames dropped for repeating what the server has seen: older than the newest, or the newest again.
uint64_t Repeated(const StatsInfo& stats) { return Dropped(stats, "stale") + Dropped(stats, "duplicate"); }

// The server's stats once it has accepted `frames` and dropped `repeated` (or after a timeout), and
// nothing more has come for a while.
StatsInfo SettledStats(server::Server& server, uint64_t frames, uint64_t repeated) {
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  StatsInfo stats = server.LatestStats();
  while ((stats.frames_in < frames || Repeated(stats) < repeated) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(20ms);
    stats = server.LatestStats();
  }
  std::this_thread::sleep_for(150ms);  // three stats intervals: anything still arriving shows
  return server.LatestStats();
}

TEST(ReplaySessions, ASourceRecordingReplayedAgainIsAcceptedOnlyWithNewSessions) {
  const std::string& path = SourceRecording();
  // Each pass is a new socket: it takes the stream once the last pass's has been silent this long
  // (SettledStats waits longer).
  server::ServerConfig config = server::DefaultServerConfig();
  config.stream_timeout_ms = 100;
  test::RunningServer server(std::move(config));
  ReplayOptions options;
  options.destination = server.ingress();
  options.speed = 2;

  // As recorded: the first pass is new to the server, the second repeats its sessions and sequences.
  options.exact = true;
  Result<ReplayReport> first = Replay(path, options);
  ASSERT_TRUE(first.ok()) << first.message();
  EXPECT_EQ(first->new_sessions, 0u);
  StatsInfo stats = SettledStats(server.get(), kFrames, 0);
  EXPECT_EQ(stats.frames_in, kFrames);
  Result<ReplayReport> second = Replay(path, options);
  ASSERT_TRUE(second.ok()) << second.message();
  stats = SettledStats(server.get(), kFrames, kFrames);
  EXPECT_EQ(stats.frames_in, kFrames) << "an exact second pass is dropped whole";
  EXPECT_EQ(Dropped(stats, "stale"), kFrames - 1);
  EXPECT_EQ(Dropped(stats, "duplicate"), 1u);  // the last sequence, the stream's newest

  // New sessions per pass: both passes accepted, however often the server has seen the recording.
  options.exact = false;
  for (uint64_t pass = 1; pass <= 2; ++pass) {
    Result<ReplayReport> report = Replay(path, options);
    ASSERT_TRUE(report.ok()) << report.message();
    EXPECT_EQ(report->sent, kFrames + 1);
    EXPECT_EQ(report->new_sessions, kFrames + 1) << report->Format();
    EXPECT_NE(report->Format().find("41 with new source sessions"), std::string::npos) << report->Format();
    stats = SettledStats(server.get(), kFrames * (1 + pass), kFrames);
    EXPECT_EQ(stats.frames_in, kFrames * (1 + pass)) << "pass " << pass;
    EXPECT_EQ(Repeated(stats), kFrames) << "pass " << pass;
  }
  ASSERT_EQ(stats.streams.size(), 1u);
  EXPECT_EQ(stats.streams[0].name, "walk");
  EXPECT_EQ(stats.streams[0].restarts, 2u) << "each new pass is a restart of the source";
}

TEST(ReplaySessions, ExactSendsTheRecordedBytesAndEachPassHasItsOwnSession) {
  const std::string& path = SourceRecording();
  const std::vector<Buffer> recorded = Recorded(path);
  ASSERT_EQ(recorded.size(), kFrames + 1);
  const uint64_t recorded_session = AsAnnouncement(recorded[0]).session();
  {
    test::DatagramCollector collector;
    Result<ReplayReport> report = Replay(path, ReplayOptions{.destination = collector.endpoint(), .speed = 4, .exact = true});
    ASSERT_TRUE(report.ok()) << report.message();
    const std::vector<test::CollectedDatagram> got = collector.Wait(recorded.size());
    ASSERT_EQ(got.size(), recorded.size());
    for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].bytes, recorded[i]) << "datagram " << i;
  }
  // Looped: every pass keeps the recorded sequences and bytes but for the session, one session per pass.
  test::DatagramCollector collector;
  std::atomic<bool> stop{false};
  std::thread stopper([&] {
    std::this_thread::sleep_for(300ms);
    stop = true;
  });
  Result<ReplayReport> report =
      Replay(path, ReplayOptions{.destination = collector.endpoint(), .speed = 4, .loop = true}, &stop);
  stopper.join();
  ASSERT_TRUE(report.ok()) << report.message();
  ASSERT_GE(report->passes, 3u);
  const std::vector<test::CollectedDatagram> got = collector.Wait(report->sent);
  ASSERT_EQ(got.size(), report->sent);
  std::set<uint64_t> sessions{recorded_session};
  uint64_t session = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    const Buffer& want = recorded[i % recorded.size()];
    const Buffer& sent = got[i].bytes;
    ASSERT_EQ(sent.size(), want.size()) << i;
    const std::vector<size_t> changed = Differences(want, sent);
    ASSERT_FALSE(changed.empty()) << i;
    ASSERT_LE(changed.back() - changed.front(), 7u) << i;
    if (i % recorded.size() == 0) {
      session = AsAnnouncement(sent).session();
      EXPECT_TRUE(sessions.insert(session).second) << "pass " << i / recorded.size() << " has a session of its own";
    } else {
      const fb::SourceFrame& frame = AsFrame(sent);
      ASSERT_EQ(frame.session(), session) << i;
      ASSERT_EQ(frame.sequence(), AsFrame(want).sequence()) << i;
    }
  }
}

}  // namespace
}  // namespace animera::tools
