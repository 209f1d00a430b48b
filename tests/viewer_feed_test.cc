// SPDX-License-Identifier: MIT
//
// The running viewer's feed over loopback (viewer_harness.h): its poses, stats and coverage against the
// server's, targets by their configured name, a page that stops reading, and the planted feet of an
// output with contacts on.
#include <algorithm>

#include "client/subscriber.h"
#include "viewer_harness.h"

namespace animera::viewer {
namespace {

using namespace harness;
using namespace std::chrono_literals;
using nlohmann::json;

TEST(Viewer, FeedCarriesTheServersPosesStatsAndCoverage) {
  Running r;
  ASSERT_TRUE(r.viewer);
  SubscriptionRequest request;
  request.stream = "mocap";
  request.character = "humanik";
  Result<client::Subscriber> subscriber = client::Subscriber::Subscribe(r.server->Bound("subscribers")[0], request);
  ASSERT_TRUE(subscriber.ok()) << subscriber.message();
  client::TargetFrame sent;
  ASSERT_TRUE(subscriber->WaitForFrame(0, 3s, sent));

  Connection page(r.viewer->address());
  ASSERT_TRUE(page.Upgrade());
  // The scene that lists the subscription (the first may come before the engine's Tick published it).
  json scene;
  for (int i = 0; i < 200 && (scene.is_null() || scene["targets"].empty()); ++i) scene = page.Next("scene");
  ASSERT_FALSE(scene.is_null());
  ASSERT_EQ(scene["streams"].size(), 1u);
  EXPECT_EQ(scene["streams"][0]["name"], "mocap");
  EXPECT_EQ(scene["streams"][0]["joints"].size(), r.cmu.size());
  ASSERT_EQ(scene["targets"].size(), 1u);
  const json& target = scene["targets"][0];
  EXPECT_EQ(target["character"], "humanik");
  EXPECT_EQ(target["skeleton"], "HumanIK");
  EXPECT_EQ(target["subscriptions"], 1);
  EXPECT_EQ(target["coverage"]["summary"], subscriber->ack().message);
  EXPECT_EQ(target["joints"].get<std::vector<std::string>>(), subscriber->ack().target_joints);

  // A frame with both poses: the source as sent, the target as the subscriber received it.
  json frame;
  for (int i = 0; i < 200 && (frame.is_null() || frame["targets"].empty() || frame["targets"][0]["writes"] == 0); ++i) frame = page.Next("frame");
  ASSERT_FALSE(frame.is_null());
  const json& source = frame["streams"][0];
  const std::vector<glm::dvec3> want_source = ReferencePositions(r.cmu, r.pose, 0, r.root);
  ASSERT_EQ(source["p"].size(), 3 * r.cmu.size());
  for (size_t j = 0; j < r.cmu.size(); ++j) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(source["p"][3 * j + static_cast<size_t>(k)].get<double>(), want_source[j][k], 1e-4) << r.cmu[j].name;
  }
  ASSERT_TRUE(subscriber->Latest(sent));
  const Skeleton humanik = Builtin("humanik.skel");
  const std::vector<glm::dvec3> want_target = ReferencePositions(humanik, sent.rotations, sent.root_joint, sent.root_position);
  const json& got = frame["targets"][0];
  ASSERT_EQ(got["p"].size(), 3 * humanik.size());
  for (size_t j = 0; j < humanik.size(); ++j) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(got["p"][3 * j + static_cast<size_t>(k)].get<double>(), want_target[j][k], 1e-4) << humanik[j].name;
  }
  ASSERT_EQ(got["fidelity"].size(), humanik.size());
  size_t measured = 0;
  for (const json& d : got["fidelity"]) measured += d.is_number();
  EXPECT_GE(measured, 10u);

  // Frames keep coming, each with a later tick.
  const json later = page.Next("frame");
  ASSERT_FALSE(later.is_null());
  EXPECT_GT(later["tick"].get<uint64_t>(), frame["tick"].get<uint64_t>());

  // A stats message is the server's own snapshot: find the one the server holds now.
  bool matched = false;
  for (int i = 0; i < 50 && !matched; ++i) {
    const json stats = page.Next("stats");
    ASSERT_FALSE(stats.is_null());
    const StatsInfo server_stats = r.server->LatestStats();
    if (stats["uptime_ns"].get<uint64_t>() != server_stats.uptime_ns) continue;
    matched = true;
    EXPECT_EQ(stats["frames_in"].get<uint64_t>(), server_stats.frames_in);
    EXPECT_EQ(stats["frames_out"].get<uint64_t>(), server_stats.frames_out);
    EXPECT_EQ(stats["subscribers"].get<uint32_t>(), server_stats.subscribers);
    ASSERT_EQ(stats["latency"].size(), server_stats.latency.size());
    for (size_t l = 0; l < server_stats.latency.size(); ++l) {
      EXPECT_EQ(stats["latency"][l]["stage"], server_stats.latency[l].stage);
      EXPECT_EQ(stats["latency"][l]["p99_ns"].get<uint64_t>(), server_stats.latency[l].p99_ns);
    }
    EXPECT_EQ(stats["drops"].size(), server_stats.drops.size());
  }
  EXPECT_TRUE(matched) << "no stats message equal to the server's snapshot";
  EXPECT_EQ(r.viewer->counters().pages, 1u);
}

// A character is listed by the name the configuration gives it, not by its file's own name (a glTF's
// is often its root node's, "Armature").
TEST(Viewer, TargetsAreListedByTheConfigurationsName) {
  Running r({}, [](server::ServerConfig& config) { config.characters["hero"] = std::make_shared<const Skeleton>(Builtin("humanik.skel")); });
  ASSERT_TRUE(r.viewer);
  SubscriptionRequest request;
  request.stream = "mocap";
  request.character = "hero";
  Result<client::Subscriber> subscriber = client::Subscriber::Subscribe(r.server->Bound("subscribers")[0], request);
  ASSERT_TRUE(subscriber.ok()) << subscriber.message();
  Connection page(r.viewer->address());
  ASSERT_TRUE(page.Upgrade());
  json scene;
  for (int i = 0; i < 200 && (scene.is_null() || scene["targets"].empty()); ++i) scene = page.Next("scene");
  ASSERT_FALSE(scene.is_null());
  ASSERT_EQ(scene["targets"].size(), 1u);
  EXPECT_EQ(scene["targets"][0]["character"], "hero");
  EXPECT_EQ(scene["targets"][0]["skeleton"], "HumanIK");
  EXPECT_EQ(scene["targets"][0]["delivery"], "latest");
  ASSERT_EQ(scene["streams"].size(), 1u);
  EXPECT_EQ(scene["streams"][0]["character"], r.cmu.name()) << "a skeleton the stream announced keeps its own name";
}

// A page that stops reading gets nothing queued for it: once its connection is full the viewer skips
// the frames it cannot take, sends the newest when it reads again, and goes on serving another page.
TEST(Viewer, APageThatStopsReadingIsSkippedNotQueued) {
  Running r;
  ASSERT_TRUE(r.viewer);
  Connection stalled(r.viewer->address(), 4096);
  ASSERT_TRUE(stalled.Upgrade());
  const json first = stalled.Next("frame");
  ASSERT_FALSE(first.is_null());
  std::this_thread::sleep_for(3s);  // about 180 frame messages of some 2 KB: far beyond the buffers
  const uint64_t ticks = r.viewer->counters().ticks;
  uint64_t received = 0, last = first["tick"].get<uint64_t>();
  while (last < ticks) {
    const json m = stalled.Next("frame");
    ASSERT_FALSE(m.is_null());
    last = m["tick"].get<uint64_t>();
    ++received;
  }
  EXPECT_LT(received, ticks - first["tick"].get<uint64_t>()) << "every frame was queued for the stalled page";
  EXPECT_GT(r.viewer->counters().frames_skipped, 0u);
  Connection live(r.viewer->address());
  ASSERT_TRUE(live.Upgrade());
  const json a = live.Next("frame"), b = live.Next("frame");
  ASSERT_FALSE(a.is_null());
  ASSERT_FALSE(b.is_null());
  EXPECT_GT(b["tick"].get<uint64_t>(), a["tick"].get<uint64_t>());
}

// Through the running server: a source standing still is planted on both feet, so the feed marks both
// feet of a HumanIK with contacts on planted, locked under its feet as shown, and a HumanIK with
// contacts off has no contacts.
TEST(Viewer, FeedMarksThePlantedFeetOfAnOutputWithContactsOn) {
  Running r;
  ASSERT_TRUE(r.viewer);
  std::vector<client::Subscriber> subscribers;
  for (const bool contacts : {false, true}) {
    SubscriptionRequest request;
    request.stream = "mocap";
    request.character = "humanik";
    request.retarget.contacts = contacts;
    Result<client::Subscriber> s = client::Subscriber::Subscribe(r.server->Bound("subscribers")[0], request);
    ASSERT_TRUE(s.ok()) << s.message();
    subscribers.push_back(std::move(*s));
  }
  Connection page(r.viewer->address());
  ASSERT_TRUE(page.Upgrade());
  json scene;
  for (int i = 0; i < 200 && (scene.is_null() || scene["targets"].size() < 2); ++i) scene = page.Next("scene");
  ASSERT_FALSE(scene.is_null());
  ASSERT_EQ(scene["targets"].size(), 2u);
  const Skeleton humanik = Builtin("humanik.skel");
  std::string with_contacts;
  size_t with_contacts_at = 0;  // its place in the scene's targets
  for (size_t i = 0; i < scene["targets"].size(); ++i) {
    const json& t = scene["targets"][i];
    ASSERT_TRUE(t.contains("contacts")) << "each target says whether its output has contacts on";
    if (t["contacts"].is_null()) continue;
    with_contacts = t["id"];
    with_contacts_at = i;
    const json& feet = t["contacts"]["feet"];
    ASSERT_EQ(feet.size(), 2u);
    EXPECT_EQ(humanik[feet[0]["ankle"].get<size_t>()].name, "LeftFoot");
    EXPECT_EQ(humanik[feet[1]["ankle"].get<size_t>()].name, "RightFoot");
  }
  ASSERT_FALSE(with_contacts.empty()) << "one target's scene has contacts";

  // Once both feet have blended in, each lock is under its ankle as the feed shows it.
  json frame, feet;
  for (int i = 0; i < 300; ++i) {
    frame = page.Next("frame");
    ASSERT_FALSE(frame.is_null());
    for (const json& t : frame["targets"]) {
      ASSERT_TRUE(t.contains("contacts"));
      if (t["id"] != with_contacts) {
        EXPECT_TRUE(t["contacts"].is_null());
      } else {
        feet = t["contacts"];
      }
    }
    if (!feet.is_null() && feet[0]["weight"] == 1 && feet[1]["weight"] == 1) break;
  }
  ASSERT_FALSE(feet.is_null());
  const json& target = *std::find_if(frame["targets"].begin(), frame["targets"].end(), [&](const json& t) { return t["id"] == with_contacts; });
  for (size_t side = 0; side < 2; ++side) {
    const json& foot = feet[side];
    EXPECT_EQ(foot["planted"], true) << side;
    EXPECT_EQ(foot["heel"], true) << side;
    EXPECT_DOUBLE_EQ(foot["weight"].get<double>(), 1.0) << side;
    const size_t ankle = scene["targets"][with_contacts_at]["contacts"]["feet"][side]["ankle"].get<size_t>();
    for (const size_t k : {size_t{0}, size_t{2}}) {
      EXPECT_NEAR(foot["heel_lock"][k].get<double>(), target["p"][3 * ankle + k].get<double>(), 1e-3) << side << " axis " << k;
    }
  }
}

}  // namespace
}  // namespace animera::viewer
