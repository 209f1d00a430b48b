// SPDX-License-Identifier: MIT
//
// Every mocap system we take, end to end over loopback: CMU 01_01 played as the system's software would
// stream it (emulators/, `play --as`) -> the server's listener of that name (protocols/) -> a recorder
// subscribed with the humanik character equals the offline retarget of the same capture through the
// system's skeleton (capture -> the system's built-in character -> humanik) within 1e-4 rad, on at least
// 99 % of the frames sent. One test per row of the emulator table, so a new system is covered by its row.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "emulators/emulator.h"
#include "io/formats.h"
#include "kernel/retarget_job.h"
#include "loopback.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "rig/retarget_clip.h"
#include "test_support.h"
#include "tools/player.h"
#include "tools_support.h"

namespace animera {
namespace {

using namespace std::chrono_literals;

class PlayedAs : public ::testing::TestWithParam<const emulators::EmulatorKind*> {};

TEST_P(PlayedAs, EqualsTheOfflineRetargetThroughTheSystemsSkeleton) {
  const emulators::EmulatorKind& system = *GetParam();
  const BvhFile& capture = tools::Capture();
  const Skeleton suit = LoadCharacter(std::string(system.character), SkeletonOnly()).value().skeleton;
  const Skeleton humanik = LoadCharacter("humanik", SkeletonOnly()).value().skeleton;
  // The capture on the system's skeleton, as `play --as` makes it.
  const Retarget onto_suit = BuildRetarget(capture.skeleton, suit, AutoJointMap(capture.skeleton, suit)).value();
  const Motion on_suit = RetargetClip(onto_suit, capture.motion);

  server::ServerConfig config = server::DefaultServerConfig();
  config.publish_every_frame = true;  // every frame retargeted, so the count measures the path, not the machine
  // Each Play is a new socket: it takes the stream once the last one's has been silent this long.
  config.stream_timeout_ms = 100;
  ASSERT_TRUE(config.Listen(system.name, {"127.0.0.1:0"}).ok());
  test::RunningServer server(std::move(config));
  const net::Endpoint listener = server.get().Bound(system.name).at(0);

  emulators::Actor actor;
  actor.name = "Performer";
  actor.id = 3;
  std::unique_ptr<emulators::Emulator> emulator = system.make(suit, actor).value();
  tools::PlayOptions play;
  play.server = listener;
  play.emulator = emulator.get();
  play.fps = 480;

  // A few frames first, to learn the stream's name: each protocol names its actors its own way.
  play.max_frames = 20;
  ASSERT_TRUE(tools::Play(suit, on_suit, play).ok());
  std::string stream;
  for (int i = 0; i < 100 && stream.empty(); ++i) {
    std::this_thread::sleep_for(20ms);
    for (const StreamInfo& s : server.get().LatestStats().streams) stream = s.name;
  }
  ASSERT_FALSE(stream.empty()) << "no stream from " << system.name;

  const std::string path = ::testing::TempDir() + "systems_" + std::to_string(::getpid()) + "_" + std::string(system.name) + ".rec";
  tools::RecordOptions record;
  record.path = path;
  record.server = server.subscribers();
  record.subscription.stream = stream;
  record.subscription.target = humanik;
  tools::RunningRecorder recorder(record);
  std::this_thread::sleep_for(200ms);  // subscribed and built before the capture starts

  play.max_frames = 0;
  Result<tools::PlayReport> played = tools::Play(suit, on_suit, play);
  ASSERT_TRUE(played.ok()) << played.message();
  std::this_thread::sleep_for(200ms);
  const tools::RecordReport& recorded = recorder.Finish();
  ASSERT_TRUE(recorded.failure.empty()) << recorded.failure;

  const tools::DumpOutput csv = tools::RunDump(path, true);
  std::remove(path.c_str());
  ASSERT_TRUE(csv.report.ok()) << csv.report.message();
  const std::vector<tools::CsvRow> rows = tools::ParseCsv(csv.out);
  ASSERT_EQ(rows.size() % humanik.size(), 0u);
  ASSERT_FALSE(rows.empty());

  // The offline retarget: the capture on the system's skeleton, onto humanik.
  const Retarget onto_target = BuildRetarget(suit, humanik, AutoJointMap(suit, humanik)).value();
  const int root_joint = static_cast<int>(onto_target.table.root.target_joint);
  std::vector<Quat> want(humanik.size());
  Vec3 want_root(0.0f);
  const auto worst = [&](size_t at, size_t f) {
    EXPECT_TRUE((RetargetJob{&onto_target.table, on_suit.Frame(f), on_suit.root_positions[f], want, &want_root}.Run()));
    double angle = 0, distance = 0;
    for (size_t j = 0; j < humanik.size(); ++j) {
      angle = std::max(angle, AngleBetween(rows[at + j].q, want[j]));
      if (static_cast<int>(j) == root_joint) {
        distance = glm::length(rows[at + j].p - want_root) / std::max(1.0f, glm::length(want_root));
      }
    }
    return std::pair{angle, distance};
  };
  // Which capture frame a sequence number is: protocols number frames their own way, so the first
  // frame recorded is found among the capture's, and the rest follow by sequence.
  size_t first = 0;
  double best = 1e9;
  for (size_t f = 0; f < on_suit.frame_count(); ++f) {
    const double a = worst(0, f).first;
    if (a < best) best = a, first = f;
  }
  size_t frames = 0, exact = 0;
  double largest = 0;
  for (size_t at = 0; at < rows.size(); at += humanik.size(), ++frames) {
    const int64_t f = static_cast<int64_t>(first) + static_cast<int64_t>(rows[at].sequence - rows[0].sequence);
    ASSERT_GE(f, 0);
    ASSERT_LT(f, static_cast<int64_t>(on_suit.frame_count())) << "sequence " << rows[at].sequence;
    const auto [angle, distance] = worst(at, static_cast<size_t>(f));
    largest = std::max(largest, angle);
    if (angle <= 1e-4 && distance <= 1e-4) ++exact;
  }
  std::printf("%s: %zu of %llu frames received, %zu within 1e-4 rad (largest error %.3g rad)\n", std::string(system.name).c_str(),
              frames, static_cast<unsigned long long>(played->frames), exact, largest);
  EXPECT_GE(static_cast<double>(exact), 0.99 * static_cast<double>(played->frames));
}

std::string RowName(const ::testing::TestParamInfo<const emulators::EmulatorKind*>& info) { return std::string(info.param->name); }

std::vector<const emulators::EmulatorKind*> Rows() {
  std::vector<const emulators::EmulatorKind*> rows;
  for (const emulators::EmulatorKind& k : emulators::EmulatorKinds()) rows.push_back(&k);
  return rows;
}

INSTANTIATE_TEST_SUITE_P(Systems, PlayedAs, ::testing::ValuesIn(Rows()), RowName);

}  // namespace
}  // namespace animera
