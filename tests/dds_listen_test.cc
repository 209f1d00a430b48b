// SPDX-License-Identifier: MIT
//
// `animera dds-listen`'s room (tools/dds_listen.h) on loopback: a server publishes CMU 01_01 retargeted
// onto humanik on a DDS topic; DdsListen takes a given number of samples and writes them as CSV, one row
// per joint, each sample equal to the offline retarget of its sequence within 1e-4 rad; its listing has
// a line per sample. Its stops: the sample count, the duration on a silent topic, the stop flag.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "kernel/retarget_job.h"
#include "loopback.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "server/config.h"
#include "test_support.h"
#include "tools/dds_listen.h"
#include "tools/player.h"
#include "tools_support.h"

namespace animera {
namespace {

// Cyclone DDS on the loopback interface alone (no multicast there): discovery by unicast.
void UseLoopbackOnly() {
  const std::string path = ::testing::TempDir() + "cyclonedds_listen_" + std::to_string(::getpid()) + ".xml";
  std::ofstream(path) << "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
                         "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
                         "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";
  ::setenv("CYCLONEDDS_URI", ("file://" + path).c_str(), 1);
}

// A domain of its own per run, so tests running at once on one machine never see each other's samples.
uint32_t TestDomain() { return 1 + static_cast<uint32_t>(::getpid()) % 200; }

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream in(line);
  for (std::string f; std::getline(in, f, ',');) fields.push_back(f);
  return fields;
}

// Runs DdsListen on a temporary file while `play` feeds a server publishing on `topic`; the file's text.
std::string ListenWhilePlaying(const tools::DdsListenOptions& options, uint64_t frames, tools::DdsListenReport& report) {
  const std::string line = "destination dds topic " + options.reader.topic + " stream walk character humanik domain " +
                           std::to_string(options.reader.domain) + "\n";
  server::ServerConfig config = server::ParseServerConfig(line, "dds.conf").value();
  config.publish_every_frame = true;
  std::FILE* out = std::tmpfile();
  std::thread listener([&] { report = tools::DdsListen(options, out).value(); });
  {
    test::RunningServer server(config);
    tools::PlayOptions play;
    play.server = server.ingress();
    play.stream = "walk";
    play.fps = 120;
    play.max_frames = frames;
    EXPECT_TRUE(tools::Play(tools::Capture().skeleton, tools::Capture().motion, play).ok());
    listener.join();
  }
  return test::ReadAndClose(out);
}

TEST(DdsListen, WritesTheSamplesAsRowsEqualToTheOfflineRetargetAndStopsAfterN) {
  UseLoopbackOnly();
  tools::DdsListenOptions options;
  options.reader = {"animera_listen_rows", TestDomain(), false};
  options.max_samples = 120;
  options.duration_ns = 20'000'000'000;  // a bound should discovery fail; the count is what stops it
  options.csv = true;
  tools::DdsListenReport report;
  const std::string text = ListenWhilePlaying(options, 480, report);  // 4 s: discovery takes the first few hundred ms
  EXPECT_EQ(report.samples, 120u);
  EXPECT_FALSE(report.stopped);

  std::stringstream in(text);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "sample,joint,qx,qy,qz,qw,px,py,pz,sequence,capture_time_ns,pose_time_ns,server_receive_time_ns,"
                    "server_send_time_ns,arrival_ns,stream,character,session,generation");
  const BvhFile& capture = tools::Capture();
  const Skeleton& humanik = *server::DefaultServerConfig().characters.at("humanik");
  const Retarget retarget = BuildRetarget(capture.skeleton, humanik, AutoJointMap(capture.skeleton, humanik)).value();
  std::map<uint64_t, std::vector<std::vector<std::string>>> samples;  // sample -> its rows
  for (std::string row; std::getline(in, row);) {
    const std::vector<std::string> f = Split(row);
    ASSERT_EQ(f.size(), 19u) << row;
    samples[std::stoull(f[0])].push_back(f);
  }
  ASSERT_EQ(samples.size(), 120u);
  EXPECT_EQ(samples.begin()->first, 0u);
  EXPECT_EQ(samples.rbegin()->first, 119u);
  std::vector<Quat> want(humanik.size());
  Vec3 want_root(0.0f);
  uint64_t previous = 0;
  for (const auto& [sample, rows] : samples) {
    ASSERT_EQ(rows.size(), humanik.size()) << "sample " << sample;
    const uint64_t sequence = std::stoull(rows[0][9]);
    EXPECT_GT(sequence, previous) << "in order, each once";
    previous = sequence;
    const size_t frame = static_cast<size_t>(sequence - 1);  // the player numbers frames from 1
    ASSERT_TRUE((RetargetJob{&retarget.table, capture.motion.Frame(frame), capture.motion.root_positions[frame], want, &want_root}.Run()));
    for (size_t j = 0; j < rows.size(); ++j) {
      const std::vector<std::string>& r = rows[j];
      EXPECT_EQ(std::stoul(r[1]), j);
      EXPECT_EQ(r[15], "walk");
      EXPECT_EQ(r[16], "humanik");
      const Quat got{std::stof(r[2]), std::stof(r[3]), std::stof(r[4]), std::stof(r[5])};
      EXPECT_LE(AngleBetween(got, want[j]), 1e-4) << "sequence " << sequence << " joint " << j;
      EXPECT_NE(r[10], "0") << "a capture time";
      EXPECT_GE(std::stoull(r[14]), std::stoull(r[13])) << "arrival after the server's send (one machine, one clock)";
    }
  }
}

TEST(DdsListen, ListsOneLinePerSample) {
  UseLoopbackOnly();
  tools::DdsListenOptions options;
  options.reader = {"animera_listen_lines", TestDomain(), false};
  options.max_samples = 10;
  options.duration_ns = 20'000'000'000;
  std::FILE* progress = std::tmpfile();
  options.progress = progress;
  tools::DdsListenReport report;
  const std::string text = ListenWhilePlaying(options, 360, report);
  EXPECT_EQ(test::ReadAndClose(progress), "dds-listen: found 1 writer(s) of topic 'animera_listen_lines'\n") << "once, the server's writer";
  std::stringstream in(text);
  size_t lines = 0;
  for (std::string line; std::getline(in, line); ++lines) {
    EXPECT_EQ(line.rfind("sample " + std::to_string(lines) + ": 'walk' on 'humanik' seq ", 0), 0u) << line;
    EXPECT_NE(line.find(", 22 joints, root joint 0; capture "), std::string::npos) << line;
  }
  EXPECT_EQ(lines, 10u);
  EXPECT_NE(report.Format(options).find("took 10 samples"), std::string::npos) << report.Format(options);
}

TEST(DdsListen, ASilentTopicEndsAtTheDurationAndAtTheStopFlag) {
  UseLoopbackOnly();
  tools::DdsListenOptions options;
  options.reader = {"animera_listen_silent", TestDomain(), false};
  options.duration_ns = 300'000'000;
  std::FILE* out = std::tmpfile();
  std::FILE* progress = std::tmpfile();
  options.progress = progress;
  const tools::DdsListenReport timed = tools::DdsListen(options, out).value();
  EXPECT_EQ(test::ReadAndClose(progress), "") << "no writer, so none found";
  options.progress = nullptr;
  EXPECT_EQ(timed.samples, 0u);
  EXPECT_GE(timed.duration_ns, 300'000'000u);
  EXPECT_LT(timed.duration_ns, 5'000'000'000u);
  EXPECT_FALSE(timed.stopped);
  options.duration_ns = 0;
  const std::atomic<bool> stop{true};
  const tools::DdsListenReport stopped = tools::DdsListen(options, out, &stop).value();
  EXPECT_TRUE(stopped.stopped);
  EXPECT_EQ(std::ftell(out), 0) << "nothing written";
  std::fclose(out);
}

}  // namespace
}  // namespace animera
