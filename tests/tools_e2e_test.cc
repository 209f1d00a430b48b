// SPDX-License-Identifier: MIT
//
// The tools together over real loopback sockets: play -> serve -> record (subscribed, with the target
// skeleton inline) -> dump --csv equals the offline retarget of the same capture; record --listen
// holds the player's own datagrams; replay sends a recording back byte for byte with its timing; and
// damaged recordings through the dump and replay entry points, with their messages.
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "io/bvh.h"
#include "io/skeleton_file.h"
#include "io/formats.h"
#include "kernel/retarget_job.h"
#include "loopback.h"
#include "net/udp_socket.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "server/server.h"
#include "test_support.h"
#include "tools/dump.h"
#include "tools/player.h"
#include "tools/recorder.h"
#include "tools/recording.h"
#include "tools/replayer.h"
#include "tools_support.h"

namespace animera::tools {
namespace {

using namespace std::chrono_literals;
using test::RunningServer;
using Datagram = test::CollectedDatagram;
using Collector = test::DatagramCollector;

::testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "tools_e2e_" + std::to_string(::getpid()) + "_" + name;
}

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
  std::this_thread::sleep_for(100ms);  // subscribed (pending) before the source starts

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

TEST(ToolsEndToEnd, ARecorderKeepsItsSubscriptionAliveWithHeartbeats) {
  server::ServerConfig config = server::DefaultServerConfig();
  config.heartbeat_interval_ms = 50;
  config.subscription_expiry_ms = 200;
  RunningServer server(config);
  const std::string path = TempPath("heartbeats.rec");
  RecordOptions record;
  record.path = path;
  record.server = server.subscribers();
  record.subscription.stream = "mocap";
  record.subscription.character = "humanik";
  RunningRecorder recorder(record);
  PlayOptions play;
  play.server = server.ingress();
  play.stream = "mocap";
  play.fps = 100;
  play.max_frames = 80;  // 0.8 s: four expiry times
  const BvhFile& capture = Capture();
  Result<PlayReport> played = Play(capture.skeleton, capture.motion, play);
  ASSERT_TRUE(played.ok()) << played.message();
  std::this_thread::sleep_for(100ms);
  const RecordReport& recorded = recorder.Finish();
  ASSERT_TRUE(recorded.failure.empty()) << recorded.failure;
  EXPECT_GE(recorded.heartbeats, 8u);
  EXPECT_GE(recorded.frames, 70u) << "the subscription must not expire mid-recording";

  Result<RecordingReader> reader = RecordingReader::Open(path);
  ASSERT_TRUE(reader.ok());
  Record r;
  uint64_t last_sequence = 0;
  while (reader->Next(r) == ReadResult::kRecord) {
    if (native::Inspect(r.payload).kind == native::MessageKind::kTargetFrame) {
      last_sequence = flatbuffers::GetRoot<fb::TargetFrame>(r.payload.data())->sequence();
    }
  }
  EXPECT_GE(last_sequence, 75u);
  std::remove(path.c_str());
}

TEST(ToolsEndToEnd, ARecorderSubscribesAgainAfterTheServerRestarts) {
  server::ServerConfig config = server::DefaultServerConfig();
  config.heartbeat_interval_ms = 50;
  config.subscription_expiry_ms = 500;
  auto first = std::make_unique<RunningServer>(config);
  const net::Endpoint ingress = first->ingress(), subscribers = first->subscribers();
  const std::string path = TempPath("restart.rec");
  RecordOptions record;
  record.path = path;
  record.server = subscribers;
  record.subscription.stream = "mocap";
  record.subscription.character = "humanik";
  RunningRecorder recorder(record);
  const BvhFile& capture = Capture();
  PlayOptions play;
  play.server = ingress;
  play.stream = "mocap";
  play.fps = 200;
  play.max_frames = 20;
  ASSERT_TRUE(Play(capture.skeleton, capture.motion, play).ok());
  first.reset();  // the server goes away and comes back on the same ports, knowing nobody
  RunningServer second(config, {ingress.ToString()}, {subscribers.ToString()});
  std::this_thread::sleep_for(200ms);  // a heartbeat, its Error, and the new Subscribe
  ASSERT_TRUE(Play(capture.skeleton, capture.motion, play).ok());
  std::this_thread::sleep_for(100ms);
  const RecordReport& recorded = recorder.Finish();
  ASSERT_TRUE(recorded.failure.empty()) << recorded.failure;
  EXPECT_GE(recorded.subscribes, 2u);

  Result<RecordingReader> reader = RecordingReader::Open(path);
  ASSERT_TRUE(reader.ok());
  std::vector<fb::AckStatus> acks;
  std::set<uint64_t> sessions;
  uint64_t frames = 0;
  for (Record r; reader->Next(r) == ReadResult::kRecord;) {
    const native::MessageKind kind = native::Inspect(r.payload).kind;
    if (kind == native::MessageKind::kSubscriptionAck) {
      acks.push_back(flatbuffers::GetRoot<fb::SubscriptionAck>(r.payload.data())->status());
    } else if (kind == native::MessageKind::kTargetFrame) {
      sessions.insert(flatbuffers::GetRoot<fb::TargetFrame>(r.payload.data())->source_session());
      ++frames;
    }
  }
  // Ok from the first server, the second's Error to a heartbeat, then its acknowledgement.
  ASSERT_GE(acks.size(), 3u);
  EXPECT_NE(std::find(acks.begin(), acks.end(), fb::AckStatus::Error), acks.end());
  EXPECT_EQ(acks.back(), fb::AckStatus::Ok);
  EXPECT_EQ(sessions.size(), 2u) << "frames from both runs of the player";
  EXPECT_GE(frames, 30u);
  std::remove(path.c_str());
}

TEST(ToolsEndToEnd, RecordingFailsClearlyWithoutAServerOrWithARefusal) {
  const std::string path = TempPath("refused.rec");
  {
    net::Endpoint nobody;
    {
      Result<net::UdpSocket> s = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0));
      ASSERT_TRUE(s.ok());
      nobody = s->LocalEndpoint();
    }
    RecordOptions record;
    record.path = path;
    record.server = nobody;
    record.subscription.stream = "mocap";
    record.subscription.character = "humanik";
    record.ack_timeout = 300ms;
    Result<Recorder> recorder = Recorder::Open(record);
    ASSERT_TRUE(recorder.ok()) << recorder.message();
    const RecordReport report = recorder->Run();
    EXPECT_TRUE(Contains(report.failure, "no answer within 300 ms (4 attempts)")) << report.failure;
    EXPECT_EQ(report.records, 0u);
  }
  {
    RunningServer server;
    RecordOptions record;
    record.path = path;
    record.server = server.subscribers();
    record.subscription.stream = "mocap";
    record.subscription.character = "no-such-rig";
    Result<Recorder> recorder = Recorder::Open(record);
    ASSERT_TRUE(recorder.ok()) << recorder.message();
    const RecordReport report = recorder->Run();
    EXPECT_TRUE(Contains(report.failure, "refused by the server: ")) << report.failure;
    EXPECT_TRUE(Contains(report.failure, "no-such-rig")) << report.failure;
    EXPECT_EQ(report.records, 2u);  // the Challenge and the Error ack are recorded too
  }
  std::remove(path.c_str());
}

TEST(ToolsEndToEnd, ARecorderKilledOutrightLeavesAReadableFile) {
  const std::string path = TempPath("killed.rec");
  RecordOptions record;
  record.path = path;
  record.listen = net::Endpoint::LoopbackV4(0);
  Result<Recorder> recorder = Recorder::Open(record);
  ASSERT_TRUE(recorder.ok()) << recorder.message();
  const net::Endpoint to = recorder->local_endpoint();
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    (void)recorder->Run();
    ::_exit(0);
  }
  Result<net::UdpSocket> sender = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0));
  ASSERT_TRUE(sender.ok());
  std::vector<uint8_t> payload;
  constexpr int kSent = 200;
  for (int i = 0; i < kSent; ++i) {
    payload.assign(50 + static_cast<size_t>(i), static_cast<uint8_t>(i));
    ASSERT_EQ(sender->SendTo(payload, to), 0);
    std::this_thread::sleep_for(1ms);
  }
  std::this_thread::sleep_for(250ms);  // more than the flush interval
  ::kill(child, SIGKILL);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status));

  const DumpOutput listing = RunDump(path, false);
  ASSERT_TRUE(listing.report.ok()) << listing.report.message();
  EXPECT_FALSE(listing.report->lost) << listing.problems;
  EXPECT_EQ(listing.report->records, static_cast<uint64_t>(kSent));  // all older than the flush interval
  EXPECT_EQ(listing.report->not_messages, static_cast<uint64_t>(kSent));
  EXPECT_TRUE(Contains(listing.out, "not a message: a datagram that is not an AnimeraMera message"));
  Result<RecordingReader> reader = RecordingReader::Open(path);
  ASSERT_TRUE(reader.ok());
  Record r;
  for (int i = 0; reader->Next(r) == ReadResult::kRecord; ++i) {
    ASSERT_EQ(r.payload.size(), 50 + static_cast<size_t>(i));
    ASSERT_EQ(r.payload[0], static_cast<uint8_t>(i));
  }
  std::remove(path.c_str());
}

// A recording of `count` datagrams `interval_ns` apart (every tenth one a burst of two sharing a
// time, as datagrams of one receive batch do), with payloads of varied sizes. `times` gets each
// record's arrival time.
std::vector<std::vector<uint8_t>> WriteTimedRecording(const std::string& path, size_t count, uint64_t interval_ns,
                                                      std::vector<uint64_t>* times = nullptr) {
  Result<RecordingWriter> writer = RecordingWriter::Create(path, "synthetic");
  EXPECT_TRUE(writer.ok());
  std::vector<std::vector<uint8_t>> payloads;
  uint64_t t = 5'000'000'000ull;
  for (size_t i = 0; i < count; ++i) {
    std::vector<uint8_t> p(i % 7 == 0 ? 0 : 20 + (i * 37) % 1400);
    for (size_t k = 0; k < p.size(); ++k) p[k] = static_cast<uint8_t>(i * 13 + k);
    if (i % 10 != 1) t += interval_ns;
    EXPECT_TRUE(writer->Append(p, t).ok());
    if (times != nullptr) times->push_back(t);
    payloads.push_back(std::move(p));
  }
  EXPECT_TRUE(writer->Close().ok());
  return payloads;
}

TEST(ToolsEndToEnd, ReplaySendsTheRecordingByteForByteWithItsTiming) {
  const std::string path = TempPath("timed.rec");
  constexpr size_t kCount = 200;
  constexpr uint64_t kInterval = 2'000'000;
  const std::vector<std::vector<uint8_t>> payloads = WriteTimedRecording(path, kCount, kInterval);
  Collector collector;
  ReplayOptions options;
  options.destination = collector.endpoint();
  Result<ReplayReport> report = Replay(path, options);
  ASSERT_TRUE(report.ok()) << report.message();
  std::printf("replay at speed 1, 2 ms intervals: %s\n", report->Format().c_str());
  EXPECT_EQ(report->sent, kCount);
  EXPECT_EQ(report->selected, kCount);
  EXPECT_FALSE(report->lost);
  EXPECT_EQ(report->interval_error.histogram().count(), kCount - 1);
  const std::vector<Datagram> got = collector.Wait(kCount);
  ASSERT_EQ(got.size(), kCount);
  for (size_t i = 0; i < kCount; ++i) ASSERT_EQ(got[i].bytes, payloads[i]) << "datagram " << i;
  // Receive intervals of the spaced datagrams (not the bursts): median near 2 ms, total near the
  // recorded span.
  std::vector<uint64_t> intervals;
  for (size_t i = 1; i < kCount; ++i) {
    if (i % 10 != 1) intervals.push_back(got[i].receive_ns - got[i - 1].receive_ns);
  }
  std::nth_element(intervals.begin(), intervals.begin() + static_cast<ptrdiff_t>(intervals.size() / 2), intervals.end());
  EXPECT_NEAR(static_cast<double>(intervals[intervals.size() / 2]), kInterval, 0.2 * kInterval);
  const double span = static_cast<double>(intervals.size()) * kInterval;
  EXPECT_NEAR(static_cast<double>(got.back().receive_ns - got.front().receive_ns), span, 0.1 * span);
  std::remove(path.c_str());
}

TEST(ToolsEndToEnd, ReplaySelectsByTimeScalesBySpeedAndLoops) {
  const std::string path = TempPath("select.rec");
  constexpr uint64_t kInterval = 2'000'000;
  std::vector<uint64_t> times;
  const std::vector<std::vector<uint8_t>> payloads = WriteTimedRecording(path, 100, kInterval, &times);
  {
    // --from 0.05 --until 0.1: the records 50 to 100 ms after the first.
    Collector collector;
    ReplayOptions options;
    options.destination = collector.endpoint();
    options.from_seconds = 0.05;
    options.until_seconds = 0.1;
    options.speed = 4;
    Result<ReplayReport> report = Replay(path, options);
    ASSERT_TRUE(report.ok()) << report.message();
    std::vector<size_t> selected;
    for (size_t i = 0; i < times.size(); ++i) {
      if (times[i] - times[0] >= 50'000'000 && times[i] - times[0] <= 100'000'000) selected.push_back(i);
    }
    ASSERT_GT(selected.size(), 20u);
    EXPECT_EQ(report->selected, selected.size());
    const std::vector<Datagram> got = collector.Wait(selected.size());
    ASSERT_EQ(got.size(), selected.size());
    for (size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].bytes, payloads[selected[i]]) << i;
    // 50 ms of recording at four times the speed.
    EXPECT_NEAR(static_cast<double>(report->duration_ns), 12.5e6, 5e6);
  }
  {
    Collector collector;
    ReplayOptions options;
    options.destination = collector.endpoint();
    options.until_seconds = 0.02;
    options.loop = true;
    std::atomic<bool> stop{false};
    std::thread stopper([&] {
      std::this_thread::sleep_for(150ms);
      stop = true;
    });
    Result<ReplayReport> report = Replay(path, options, &stop);
    stopper.join();
    ASSERT_TRUE(report.ok()) << report.message();
    EXPECT_TRUE(report->stopped);
    EXPECT_GE(report->passes, 3u);
    const std::vector<Datagram> got = collector.Wait(report->sent);
    ASSERT_EQ(got.size(), report->sent);
    for (size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].bytes, payloads[i % report->selected]) << i;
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

TEST(ToolsEndToEnd, BadRecordingsThroughDumpAndReplay) {
  const std::string path = TempPath("bad.rec");
  const std::vector<std::vector<uint8_t>> payloads = WriteTimedRecording(path, 30, 100'000);
  std::vector<uint8_t> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const auto write = [&](std::span<const uint8_t> b) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  };
  Result<RecordingReader> probe = RecordingReader::Open(path);
  ASSERT_TRUE(probe.ok());
  std::vector<uint64_t> offsets;
  for (Record r; probe->Next(r) == ReadResult::kRecord;) offsets.push_back(r.offset);
  ASSERT_EQ(offsets.size(), 30u);

  // Cut short in the last record: 29 whole records, the cut reported, exit status "lost".
  write(std::span(bytes).first(bytes.size() - 3));
  DumpOutput d = RunDump(path, false);
  ASSERT_TRUE(d.report.ok());
  EXPECT_TRUE(d.report->lost);
  EXPECT_EQ(d.report->records, 29u);
  EXPECT_TRUE(Contains(d.problems, "animera: " + path + ": the file is cut short at byte " + std::to_string(bytes.size() - 3)));
  EXPECT_TRUE(Contains(d.problems, "record 29 at byte " + std::to_string(offsets[29])));
  EXPECT_TRUE(Contains(d.out, "damaged: " + path + ": the file is cut short"));
  {
    Collector collector;
    Result<ReplayReport> r = Replay(path, ReplayOptions{.destination = collector.endpoint()});
    ASSERT_TRUE(r.ok()) << r.message();
    EXPECT_TRUE(r->lost);
    EXPECT_EQ(r->sent, 29u);
    ASSERT_EQ(r->problems.size(), 1u);
    EXPECT_TRUE(Contains(r->problems[0], "cut short"));
    const std::vector<Datagram> got = collector.Wait(29);
    ASSERT_EQ(got.size(), 29u);
    for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].bytes, payloads[i]);
  }

  // A damaged byte in record 12: named by index and offset, then everything after it recovered.
  std::vector<uint8_t> damaged = bytes;
  damaged[offsets[12] + 8] ^= 0x10;
  write(damaged);
  d = RunDump(path, false);
  ASSERT_TRUE(d.report.ok());
  EXPECT_TRUE(d.report->lost);
  EXPECT_EQ(d.report->records, 29u);
  EXPECT_TRUE(Contains(d.problems, path + ": record 12 at byte " + std::to_string(offsets[12]) + ": checksum mismatch"));
  EXPECT_TRUE(Contains(d.problems, "skipped " + std::to_string(offsets[13] - offsets[12]) + " bytes"));
  EXPECT_TRUE(Contains(d.out, "       13 "));  // the listing goes on after the damage
  {
    Collector collector;
    Result<ReplayReport> r = Replay(path, ReplayOptions{.destination = collector.endpoint()});
    ASSERT_TRUE(r.ok()) << r.message();
    EXPECT_TRUE(r->lost);
    EXPECT_EQ(r->sent, 29u);
    ASSERT_EQ(r->problems.size(), 2u);
    EXPECT_TRUE(Contains(r->problems[0], "record 12 at byte " + std::to_string(offsets[12]) + ": checksum mismatch"));
    EXPECT_TRUE(Contains(r->problems[1], "reading on at record 13"));
    const std::vector<Datagram> got = collector.Wait(29);
    ASSERT_EQ(got.size(), 29u);
    for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].bytes, payloads[i < 12 ? i : i + 1]);
  }

  // Not a recording at all.
  const std::string bvh = test::Capture("01_01.bvh");
  d = RunDump(bvh, true);
  ASSERT_FALSE(d.report.ok());
  EXPECT_TRUE(Contains(d.report.message(), bvh + ": not an AnimeraMera recording (starts with \"HIERARCHY"));
  Result<ReplayReport> r = Replay(bvh, ReplayOptions{.destination = net::Endpoint::LoopbackV4(9)});
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r.message(), "not an AnimeraMera recording"));
  std::remove(path.c_str());
}

}  // namespace
}  // namespace animera::tools
