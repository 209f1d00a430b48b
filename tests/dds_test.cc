// SPDX-License-Identifier: MIT
//
// The DDS output end to end on loopback: a server with a `destination dds` line publishes CMU 01_01
// retargeted onto humanik, and a client::DdsReader in another process (forked before the server starts,
// so it shares nothing with it but the network) takes the samples, which equal the offline retarget of
// the same capture within 1e-4 rad. Also the destination line itself, and the record ring under two
// threads.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "base/spsc_ring.h"
#include "client/dds_reader.h"
#include "engine/engine_config.h"
#include "kernel/retarget_job.h"
#include "loopback.h"
#include "protocols/dds/pose_record.h"
#include "protocols/dds/publisher.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "server/config.h"
#include "server/send_path.h"
#include "test_support.h"
#include "tools/player.h"
#include "tools_support.h"

namespace animera {
namespace {

using namespace std::chrono_literals;

// Cyclone DDS on the loopback interface alone, which has no multicast: discovery by unicast to the
// local participants' ports.
void UseLoopbackOnly() {
  const std::string path = ::testing::TempDir() + "cyclonedds_lo_" + std::to_string(::getpid()) + ".xml";
  std::ofstream(path) << "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
                         "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
                         "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";
  ::setenv("CYCLONEDDS_URI", ("file://" + path).c_str(), 1);
}

// A domain of its own per run, so tests running at once on one machine never see each other's samples.
uint32_t TestDomain() { return 1 + static_cast<uint32_t>(::getpid()) % 200; }

// The reader's side, run in the child: every sample until `frames` came or none came for a second
// (after the first), written as text lines "sequence session joints q0x q0y q0z q0w ...".
[[noreturn]] void ReadInChild(const client::DdsReaderOptions& options, size_t frames, const std::string& out) {
  Result<client::DdsReader> reader = client::DdsReader::Open(options);
  if (!reader) {
    std::fprintf(stderr, "%s\n", reader.message().c_str());
    std::_Exit(2);
  }
  std::vector<client::DdsPose> poses;
  auto last = std::chrono::steady_clock::now();
  const auto deadline = last + 30s;
  while (poses.size() < frames && std::chrono::steady_clock::now() < deadline) {
    if (reader->Take(poses, 100'000'000) > 0) last = std::chrono::steady_clock::now();
    if (!poses.empty() && std::chrono::steady_clock::now() - last > 1s) break;
  }
  std::ofstream file(out);
  for (const client::DdsPose& p : poses) {
    file << p.stream << ' ' << p.character << ' ' << p.sequence << ' ' << timing::PackTimecode(p.timecode) << ' ' << p.rotations.size();
    char q[80];
    for (const Quat& r : p.rotations) {
      std::snprintf(q, sizeof q, " %.9g %.9g %.9g %.9g", r.x, r.y, r.z, r.w);
      file << q;
    }
    file << '\n';
  }
  file.close();
  std::_Exit(file ? 0 : 3);
}

struct ReadPose {
  std::string stream, character;
  uint64_t sequence = 0;
  std::optional<timing::Timecode> timecode;
  std::vector<Quat> rotations;
};

std::vector<ReadPose> ReadPoses(const std::string& path) {
  std::vector<ReadPose> poses;
  std::ifstream file(path);
  for (ReadPose p; file >> p.stream >> p.character >> p.sequence;) {
    size_t joints = 0;
    uint64_t timecode = 0;
    file >> timecode >> joints;
    p.timecode = timing::UnpackTimecode(timecode);
    p.rotations.resize(joints);
    for (Quat& q : p.rotations) file >> q.x >> q.y >> q.z >> q.w;
    poses.push_back(p);
  }
  return poses;
}

// The destination line's settings after its stream and character, and whether the reader asks for
// reliable delivery.
struct DdsCase {
  const char* stream;
  const char* settings;
  bool reliable;
};

class DdsOutput : public ::testing::TestWithParam<DdsCase> {};

TEST_P(DdsOutput, AReaderInAnotherProcessGetsTheOfflineRetarget) {
  UseLoopbackOnly();
  const std::string topic = "animera_test_poses";
  const std::string out = ::testing::TempDir() + "dds_read_" + std::to_string(::getpid()) + ".txt";
  constexpr size_t kFrames = 360;  // 3 s at 120 Hz: discovery takes the first few hundred milliseconds
  client::DdsReaderOptions options{topic, TestDomain(), GetParam().reliable};
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) ReadInChild(options, kFrames, out);

  server::ServerConfig config =
      server::ParseServerConfig("timecode 25\ndestination dds topic " + topic + " stream " + GetParam().stream + " character humanik domain " +
                                    std::to_string(TestDomain()) + " " + GetParam().settings + "\n",
                                "dds.conf")
          .value();
  config.publish_every_frame = true;
  const BvhFile& capture = tools::Capture();
  {
    test::RunningServer server(config);
    tools::PlayOptions play;
    play.server = server.ingress();
    play.stream = "walk";
    play.fps = 120;
    play.max_frames = kFrames;
    Result<tools::PlayReport> played = tools::Play(capture.skeleton, capture.motion, play);
    ASSERT_TRUE(played.ok()) << played.message();
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "reader exited with " << status;
  }
  const std::vector<ReadPose> poses = ReadPoses(out);
  std::remove(out.c_str());
  // Best effort on loopback loses nothing once discovery is done; the first frames may go before it.
  ASSERT_GE(poses.size(), kFrames / 2) << "samples read";
  std::printf("%zu of %zu frames read through DDS\n", poses.size(), kFrames);

  const Skeleton& humanik = *config.characters.at("humanik");
  const Retarget retarget = BuildRetarget(capture.skeleton, humanik, AutoJointMap(capture.skeleton, humanik)).value();
  std::vector<Quat> want(humanik.size());
  Vec3 want_root(0.0f);
  uint64_t previous = 0;
  for (const ReadPose& p : poses) {
    EXPECT_EQ(p.stream, "walk");
    EXPECT_EQ(p.character, "humanik");
    EXPECT_GT(p.sequence, previous) << "in order, each once";
    // With `timecode 25`, each sample carries one: its arrival's on the server clock (the player sends
    // none of its own).
    ASSERT_TRUE(p.timecode.has_value()) << "sequence " << p.sequence;
    EXPECT_EQ(p.timecode->rate, (timing::TimecodeRate{25, 1, false}));
    EXPECT_TRUE(timing::Valid(*p.timecode));
    previous = p.sequence;
    ASSERT_EQ(p.rotations.size(), humanik.size());
    // The player numbers frames from 1 in capture order.
    const size_t f = static_cast<size_t>(p.sequence - 1) % capture.motion.frame_count();
    ASSERT_TRUE((RetargetJob{&retarget.table, capture.motion.Frame(f), capture.motion.root_positions[f], want, &want_root}.Run()));
    double worst = 0;
    for (size_t j = 0; j < want.size(); ++j) worst = std::max(worst, AngleBetween(p.rotations[j], want[j]));
    EXPECT_LE(worst, 1e-4) << "sequence " << p.sequence;
  }
}

// Best effort by default; reliable, with every stream of the server on the topic (one instance each).
INSTANTIATE_TEST_SUITE_P(Qos, DdsOutput,
                         ::testing::Values(DdsCase{"walk", "", false}, DdsCase{"*", "qos reliable history 8", true}),
                         [](const ::testing::TestParamInfo<DdsCase>& p) { return p.param.reliable ? "ReliableEveryStream" : "BestEffort"; });

TEST(DdsDestination, ParsesTheLineWithItsDefaults) {
  const server::ServerConfig config = server::ParseServerConfig(
                                          "destination dds topic poses stream cmu character humanik\n"
                                          "destination dds topic stage stream * character unity qos reliable history 4 domain 7\n",
                                          "dds.conf")
                                          .value();
  ASSERT_EQ(config.destinations.size(), 2u);
  ASSERT_EQ(config.sinks.size(), 2u);
  const engine::Destination& a = config.destinations[0];
  EXPECT_EQ(a.format->name, "dds");
  EXPECT_EQ(a.character, "humanik");
  EXPECT_EQ(a.address, engine::SinkAddress(1));
  EXPECT_EQ(config.sinks[0], (server::DestinationSink{a.address, a.format, SinkSetup{"poses", "humanik", false, 1, 0}}));
  const engine::Destination& b = config.destinations[1];
  EXPECT_EQ(b.stream, engine::kEveryStream);
  EXPECT_EQ(b.address, engine::SinkAddress(2));
  EXPECT_EQ(config.sinks[1], (server::DestinationSink{b.address, b.format, SinkSetup{"stage", "unity", true, 4, 7}}));
  EXPECT_NE(a.address, b.address);
}

TEST(DdsDestination, RefusesBadSettingsNamingTheLine) {
  const std::pair<const char*, const char*> cases[] = {
      {"destination dds topic t stream s character humanik qos fast\n", "qos reliable|best-effort"},
      {"destination dds topic t stream s character humanik history 0\n", "history is 1 to 1000"},
      {"destination dds topic t stream s character humanik domain 300\n", "domain is 0 to 232"},
      {"destination dds topic t stream s character nobody\n", "no character named"},
      {"destination dds stream s character humanik\n", "expected `destination dds topic"},
      {"destination dds topic t stream s character humanik ttl 3\n", "unknown setting"},
      {"destination 127.0.0.1:9 stream s character humanik format dds\n", "has a line of its own"},
  };
  for (const auto& [line, want] : cases) {
    Result<server::ServerConfig> config = server::ParseServerConfig(line, "dds.conf");
    ASSERT_FALSE(config.ok()) << line;
    EXPECT_NE(config.message().find("dds.conf:1"), std::string::npos) << config.message();
    EXPECT_NE(config.message().find(want), std::string::npos) << config.message();
  }
}

// A sink that takes `room` datagrams and refuses the rest, as a publisher whose ring is full does.
struct CountingSink final : FrameSink {
  static inline size_t opened = 0;
  static inline size_t room = 0;
  static inline std::vector<std::vector<uint8_t>> taken;
  bool Offer(std::span<const uint8_t> d) override {
    if (taken.size() >= room) return false;
    taken.emplace_back(d.begin(), d.end());
    return true;
  }
  std::string Summary() const override { return ""; }
};
Result<std::unique_ptr<FrameSink>> OpenCountingSink(const SinkSetup&) {
  ++CountingSink::opened;
  return std::unique_ptr<FrameSink>(new CountingSink);
}

TEST(DdsDestination, TheSendPathOffersItsFramesToItsSinkAndCountsRefusalsAsNotSent) {
  const OutputFormat format{"counting", "test", false, nullptr, "", 0, "", &OpenCountingSink};
  const std::optional<SharedKey> no_key;
  std::unique_ptr<server::SendPath> path = server::SendPath::Open({}, no_key, 8).value();
  engine::Destination d;
  d.address = engine::SinkAddress(1);
  d.stream = "s";
  d.character = "humanik";
  d.format = &format;
  const std::vector<engine::Destination> destinations{d};
  const std::vector<server::DestinationSink> sinks{{d.address, &format, SinkSetup{"t", "humanik"}}};
  EXPECT_TRUE(path->Aim(destinations, {}, sinks).empty());
  CountingSink::room = 1;
  CountingSink::taken.clear();
  const uint8_t a[] = {1, 2}, b[] = {3};
  const engine::Outbound out[] = {{a, &d.address, engine::kDestinationSocket, false, true, true, 0},
                                  {b, &d.address, engine::kDestinationSocket, false, true, true, 0}};
  char sent[2] = {9, 9};
  path->Transmit(out, sent);
  EXPECT_EQ(sent[0], 1);
  EXPECT_EQ(sent[1], 0) << "refused: not sent";
  ASSERT_EQ(CountingSink::taken.size(), 1u);
  EXPECT_EQ(CountingSink::taken[0], (std::vector<uint8_t>{1, 2}));

  // A reload: the unchanged sink stays open (no new discovery), a changed one is opened anew.
  const size_t opened = CountingSink::opened;
  EXPECT_TRUE(path->Aim(destinations, {}, sinks).empty());
  EXPECT_EQ(CountingSink::opened, opened);
  const std::vector<server::DestinationSink> changed{{d.address, &format, SinkSetup{"t", "humanik", true}}};
  EXPECT_TRUE(path->Aim(destinations, {}, changed).empty());
  EXPECT_EQ(CountingSink::opened, opened + 1);
}

TEST(DdsPublisher, WritesEachRecordAndCountsWhatItCouldNotWrite) {
  UseLoopbackOnly();
  std::unique_ptr<FrameSink> publisher = dds::OpenPublisher(SinkSetup{"animera_test_summary", "humanik", false, 1, TestDomain()}).value();
  std::vector<uint8_t> record(dds::RecordBytes(2, 4));
  dds::PoseRecordHeader header;
  header.joints = 2;
  header.stream_bytes = 4;
  std::memcpy(record.data(), &header, sizeof header);
  std::memcpy(record.data() + sizeof header + 2 * sizeof(Quat), "walk", 4);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(publisher->Offer(record));
  const uint8_t torn[] = {1, 2, 3};
  EXPECT_TRUE(publisher->Offer(torn)) << "taken: the thread finds it is no record";
  const std::string want = "dds topic animera_test_summary: 3 samples written, 0 frames refused (ring full), 1 writes failed";
  for (int i = 0; i < 200 && publisher->Summary() != want; ++i) std::this_thread::sleep_for(10ms);
  EXPECT_EQ(publisher->Summary(), want);
}

TEST(SpscRing, RefusesWhenFullOrTooLargeAndKeepsOrder) {
  SpscRing ring(2, 8);
  const uint8_t a[] = {1, 2, 3}, b[] = {4}, c[] = {5}, big[9] = {};
  EXPECT_TRUE(ring.TryPush(a));
  EXPECT_TRUE(ring.TryPush(b));
  EXPECT_FALSE(ring.TryPush(c)) << "full";
  ASSERT_EQ(ring.Front().size(), 3u);
  EXPECT_EQ(ring.Front()[2], 3);
  ring.Pop();
  EXPECT_FALSE(ring.TryPush(big)) << "too large";
  EXPECT_TRUE(ring.TryPush(c));
  EXPECT_EQ(ring.Front()[0], 4);
  ring.Pop();
  EXPECT_EQ(ring.Front()[0], 5);
  ring.Pop();
  EXPECT_TRUE(ring.Front().empty());
}

TEST(SpscRing, ASleepingConsumerGetsEveryRecordInOrder) {
  SpscRing ring(4, sizeof(uint64_t));
  constexpr uint64_t kRecords = 5'000;
  std::vector<uint64_t> got;
  got.reserve(kRecords);
  std::thread consumer([&] {
    while (got.size() < kRecords) {
      const std::span<const uint8_t> r = ring.Front();
      if (r.empty()) {
        ring.Wait();
        continue;
      }
      uint64_t v = 0;
      std::memcpy(&v, r.data(), sizeof v);
      got.push_back(v);
      ring.Pop();
    }
  });
  uint64_t refused = 0;
  for (uint64_t v = 0; v < kRecords;) {
    const auto bytes = std::as_bytes(std::span(&v, 1));
    if (ring.TryPush({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()})) {
      ++v;
    } else {
      ++refused;
      std::this_thread::yield();  // two cores shared: let the consumer run
    }
  }
  consumer.join();
  ASSERT_EQ(got.size(), kRecords);
  for (uint64_t i = 0; i < kRecords; ++i) ASSERT_EQ(got[i], i);
  std::printf("%llu pushes refused while the consumer caught up\n", static_cast<unsigned long long>(refused));
}

}  // namespace
}  // namespace animera
