// SPDX-License-Identifier: MIT
//
// The recorder over real loopback sockets (tools_e2e_harness.h): its subscription kept alive with
// heartbeats and made again after the server restarts, clear failures without a server or with a
// refusal, and a readable file when it is killed outright.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <set>
#include <thread>
#include <vector>

#include "net/udp_socket.h"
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
  ASSERT_TRUE(server.WaitForSubscribers(1));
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
  std::FILE* progress = std::tmpfile();
  record.progress = progress;
  RunningRecorder recorder(record);
  ASSERT_TRUE(first->WaitForSubscribers(1));
  const BvhFile& capture = Capture();
  PlayOptions play;
  play.server = ingress;
  play.stream = "mocap";
  play.fps = 200;
  play.max_frames = 20;
  ASSERT_TRUE(Play(capture.skeleton, capture.motion, play).ok());
  first.reset();  // the server goes away and comes back on the same ports, knowing nobody
  RunningServer second(config, {ingress.ToString()}, {subscribers.ToString()});
  // A heartbeat, the new server's Error to it, and the recorder's new Subscribe.
  ASSERT_TRUE(second.WaitForSubscribers(1)) << "the recorder subscribed again";
  ASSERT_TRUE(Play(capture.skeleton, capture.motion, play).ok());
  std::this_thread::sleep_for(100ms);
  const RecordReport& recorded = recorder.Finish();
  ASSERT_TRUE(recorded.failure.empty()) << recorded.failure;
  EXPECT_GE(recorded.subscribes, 2u);
  // Told of each acknowledgement: the first server's and the second's, each before the stream started.
  EXPECT_EQ(ReadAndClose(progress), "record: subscribed (pending: the stream has not started)\n"
                                    "record: subscribed (pending: the stream has not started)\n");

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

TEST(ToolsEndToEnd, ARecorderSaysItsSubscriptionIsLiveWhenTheStreamIsAlreadyPlaying) {
  RunningServer server;
  PlayOptions play;
  play.server = server.ingress();
  play.stream = "mocap";
  play.fps = 100;
  play.max_frames = 150;
  const BvhFile& capture = Capture();
  std::thread player([&] { EXPECT_TRUE(Play(capture.skeleton, capture.motion, play).ok()); });
  for (int i = 0; i < 200 && server.get().LatestStats().streams.empty(); ++i) std::this_thread::sleep_for(10ms);
  RecordOptions record;
  record.path = TempPath("live.rec");
  record.server = server.subscribers();
  record.subscription.stream = "mocap";
  record.subscription.character = "humanik";
  std::FILE* progress = std::tmpfile();
  record.progress = progress;
  {
    RunningRecorder recorder(record);
    EXPECT_TRUE(server.WaitForSubscribers(1));
    player.join();
    EXPECT_GT(recorder.Finish().frames, 0u);
  }
  EXPECT_EQ(ReadAndClose(progress), "record: subscribed (live)\n");
  std::remove(record.path.c_str());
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

}  // namespace
}  // namespace animera::tools
