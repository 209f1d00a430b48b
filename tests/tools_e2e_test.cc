// SPDX-License-Identifier: MIT
//
// The tools together over real loopback sockets (tools_e2e_harness.h): play -> serve -> record
// (subscribed, with the target skeleton inline) -> dump --csv equals the offline retarget of the same
// capture; record --listen holds the player's own datagrams; dump lists a frame's timecode.
// (tools_e2e_recorder_test.cc keeps the recorder's subscription alive and fails clearly,
// tools_e2e_replay_test.cc replays recordings and takes damaged ones.)
#include <cstdio>
#include <sstream>
#include <vector>

#include "io/formats.h"
#include "kernel/retarget_job.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "server/server.h"
#include "test_support.h"
#include "tools/dump.h"
#include "tools/player.h"
#include "tools/recorder.h"
#include "tools/recording.h"
#include "tools_e2e_harness.h"

namespace animera::tools {
namespace {

using namespace tools_e2e_harness;
using namespace std::chrono_literals;

TEST(ToolsEndToEnd, PlayServeRecordDumpEqualsTheOfflineRetarget) {
  // Every frame retargeted: on a loaded machine the server would otherwise send only the newest of each
  // receive batch, and the count below would measure the machine's load, not the path.
  server::ServerConfig config = server::DefaultServerConfig();
  config.publish_every_frame = true;
  RunningServer server(std::move(config));
  const BvhFile& capture = Capture();
  Result<CharacterFile> humanik = LoadCharacter(test::BuiltinCharacter("humanik.skel"), SkeletonOnly());
  ASSERT_TRUE(humanik.ok()) << humanik.message();
  const std::string path = TempPath("subscribed.rec");

  RecordOptions record;
  record.path = path;
  record.server = server.subscribers();
  record.subscription.stream = "mocap";
  record.subscription.target = humanik->skeleton;
  RunningRecorder recorder(record);
  ASSERT_TRUE(server.WaitForSubscribers(1));  // subscribed (pending) before the source starts

  constexpr uint64_t kFrames = 150;
  PlayOptions play;
  play.server = server.ingress();
  play.stream = "mocap";
  play.fps = 240;
  play.max_frames = kFrames;
  Result<PlayReport> played = Play(capture.skeleton, capture.motion, play);
  ASSERT_TRUE(played.ok()) << played.message();
  std::this_thread::sleep_for(200ms);
  const RecordReport& recorded = recorder.Finish();
  ASSERT_TRUE(recorded.failure.empty()) << recorded.failure;
  EXPECT_GE(recorded.acks, 1u);
  EXPECT_EQ(recorded.records, recorded.datagrams);

  const DumpOutput listing = RunDump(path, false);
  ASSERT_TRUE(listing.report.ok()) << listing.report.message();
  EXPECT_FALSE(listing.report->lost);
  EXPECT_TRUE(Contains(listing.out, "description: subscribe " + server.subscribers().ToString() + " stream mocap"));
  EXPECT_TRUE(Contains(listing.out, "SubscriptionAck 'mocap'"));
  EXPECT_TRUE(Contains(listing.out, "coverage: 21 of 22 target joints mapped, 31 source joints"));
  EXPECT_TRUE(Contains(listing.out, "TargetFrame 'mocap' seq "));

  const DumpOutput csv = RunDump(path, true);
  ASSERT_TRUE(csv.report.ok()) << csv.report.message();
  EXPECT_EQ(csv.report->unnamed_frames, 0u);
  const std::vector<CsvRow> rows = ParseCsv(csv.out);
  const Skeleton& target = humanik->skeleton;
  ASSERT_EQ(rows.size() % target.size(), 0u);
  const Retarget rig = BuildRetarget(capture.skeleton, target, AutoJointMap(capture.skeleton, target)).value();
  const int root_joint = static_cast<int>(rig.table.root.target_joint);
  std::vector<Quat> want(target.size());
  size_t frames = 0;
  uint64_t last_sequence = 0;
  for (size_t at = 0; at < rows.size(); at += target.size(), ++frames) {
    const uint64_t sequence = rows[at].sequence;
    ASSERT_GT(sequence, last_sequence) << "frames in order";
    ASSERT_LE(sequence, kFrames);
    last_sequence = sequence;
    const size_t f = sequence - 1;
    Vec3 root(0.0f);
    ASSERT_TRUE((RetargetJob{&rig.table, capture.motion.Frame(f), capture.motion.root_positions[f], want, &root}.Run()));
    for (size_t j = 0; j < target.size(); ++j) {
      const CsvRow& row = rows[at + j];
      ASSERT_EQ(row.frame, frames);
      ASSERT_EQ(row.sequence, sequence);
      ASSERT_EQ(row.joint, target[j].name);
      ASSERT_EQ(row.q, want[j]) << "sequence " << sequence << " joint " << target[j].name;
      ASSERT_EQ(row.p, static_cast<int>(j) == root_joint ? root : Vec3(0.0f)) << "joint " << target[j].name;
      ASSERT_EQ(row.stream, "mocap");
      // The trace: capture (the player's deadline) <= source send <= server receive <= send <= arrival.
      ASSERT_LE(row.capture, row.source_send);
      ASSERT_LE(row.source_send, row.server_receive);
      ASSERT_LE(row.server_receive, row.server_send);
      ASSERT_LE(row.server_send, row.arrival);
      ASSERT_EQ(row.pose_time, row.capture) << "latest delivery: the pose instant is the capture's";
    }
  }
  // The first may go while the rig builds, and loopback may drop a few; nearly all must be there.
  std::printf("%zu of %llu frames recorded\n", frames, static_cast<unsigned long long>(kFrames));
  EXPECT_GE(frames, kFrames * 9 / 10);
  EXPECT_EQ(csv.report->frames, frames);
  std::remove(path.c_str());
}

TEST(ToolsEndToEnd, ListenRecordingHoldsThePlayersDatagramsAndTheirJointNames) {
  const BvhFile& capture = Capture();
  const std::string path = TempPath("listen.rec");
  RecordOptions record;
  record.path = path;
  record.listen = net::Endpoint::LoopbackV4(0);
  RunningRecorder recorder(record);
  PlayOptions play;
  play.server = recorder.endpoint();
  play.stream = "walk";
  play.fps = 300;
  play.max_frames = 40;
  Result<PlayReport> played = Play(capture.skeleton, capture.motion, play);
  ASSERT_TRUE(played.ok()) << played.message();
  std::this_thread::sleep_for(100ms);
  const RecordReport& recorded = recorder.Finish();
  ASSERT_TRUE(recorded.failure.empty()) << recorded.failure;
  EXPECT_EQ(recorded.records, 41u);  // loopback loses nothing: the announcement and every frame
  EXPECT_EQ(recorded.frames, 40u);
  EXPECT_NE(recorded.Format().find("recorded 41 records"), std::string::npos) << recorded.Format();

  const DumpOutput csv = RunDump(path, true);
  ASSERT_TRUE(csv.report.ok()) << csv.report.message();
  const std::vector<CsvRow> rows = ParseCsv(csv.out);
  ASSERT_EQ(rows.size(), 40 * capture.skeleton.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const size_t f = i / capture.skeleton.size(), j = i % capture.skeleton.size();
    ASSERT_EQ(rows[i].joint, capture.skeleton[j].name);
    ASSERT_EQ(rows[i].q, capture.motion.Frame(f)[j]) << "frame " << f << " joint " << j;
    ASSERT_EQ(rows[i].p, j == 0 ? capture.motion.root_positions[f] : Vec3(0.0f));
    ASSERT_EQ(rows[i].sequence, f + 1);
    ASSERT_EQ(rows[i].server_receive, 0u);
    ASSERT_EQ(rows[i].pose_time, 0u) << "a source frame has no pose instant";
  }
  std::remove(path.c_str());
}

TEST(ToolsEndToEnd, DumpListsAFramesTimecode) {
  const std::string path = TempPath("timecode.rec");
  const std::vector<Quat> rotations(4, kIdentityQuat);
  {
    Result<RecordingWriter> writer = RecordingWriter::Create(path, "timecode test");
    ASSERT_TRUE(writer.ok()) << writer.message();
    flatbuffers::FlatBufferBuilder b;
    native::BuildSourceFrame(b, {"mocap", 1, 7, 10, 20, Vec3(0.0f)}, rotations, timing::Timecode{10, 20, 30, 5, {}});
    ASSERT_TRUE(writer->Append(native::Bytes(b), 100).ok());
    const timing::Timecode df{1, 0, 0, 2, {30000, 1001, true}};
    b.Clear();
    const auto stream = b.CreateString("mocap");
    const auto vector = b.CreateVectorOfStructs(reinterpret_cast<const fb::Quat*>(rotations.data()), rotations.size());
    const fb::Timecode wire = native::ToWire(df);
    fb::TargetFrameBuilder f(b);
    f.add_stream(stream);
    f.add_sequence(1);
    f.add_rotations(vector);
    f.add_timecode(&wire);
    b.Finish(f.Finish(), fb::TargetFrameIdentifier());
    ASSERT_TRUE(writer->Append(native::Bytes(b), 200).ok());
    b.Clear();
    native::BuildSourceFrame(b, {"mocap", 2, 7, 10, 20, Vec3(0.0f)}, rotations);
    ASSERT_TRUE(writer->Append(native::Bytes(b), 300).ok());
    ASSERT_TRUE(writer->Close().ok());
  }
  const DumpOutput listing = RunDump(path, false);
  ASSERT_TRUE(listing.report.ok()) << listing.problems;
  std::istringstream lines(listing.out);
  std::vector<std::string> frames;
  for (std::string line; std::getline(lines, line);) {
    if (Contains(line, "Frame 'mocap'")) frames.push_back(line);
  }
  ASSERT_EQ(frames.size(), 3u) << listing.out;
  EXPECT_TRUE(Contains(frames[0], ", timecode 10:20:30:05")) << frames[0];
  EXPECT_FALSE(Contains(frames[0], " at ")) << "the source said no rate: " << frames[0];
  EXPECT_TRUE(Contains(frames[1], ", timecode 01:00:00;02 at 29.97 drop")) << frames[1];
  EXPECT_FALSE(Contains(frames[2], "timecode")) << frames[2];

  // The CSV's last column: each frame's label (4 rows each), empty for the frame without one.
  const DumpOutput csv = RunDump(path, true);
  const std::vector<CsvRow> rows = ParseCsv(csv.out);
  ASSERT_EQ(rows.size(), 12u) << csv.out;
  EXPECT_EQ(rows[0].timecode, "10:20:30:05");
  EXPECT_EQ(rows[4].timecode, "01:00:00;02");
  EXPECT_EQ(rows[8].timecode, "");
}

}  // namespace
}  // namespace animera::tools
