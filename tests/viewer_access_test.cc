// SPDX-License-Identifier: MIT
//
// Who may use the running viewer (viewer_harness.h): foreign origins and addresses outside the
// allowlist refused, connection caps per host and in all, and commands to the player only from a page
// of the viewer's own origin.
#include "viewer/connection_caps.h"
#include "viewer_harness.h"

namespace animera::viewer {
namespace {

using namespace harness;
using namespace std::chrono_literals;
using nlohmann::json;

// Another origin's page in a browser may not read the poses, nor one reached through a rebound DNS name,
// nor a host outside the allowlist.
TEST(Viewer, RefusesForeignOriginsAndAddressesOutsideTheAllowlist) {
  Running r;
  ASSERT_TRUE(r.viewer);
  Connection foreign(r.viewer->address());
  EXPECT_FALSE(foreign.Upgrade("http://elsewhere.example"));
  // A name rebound to 127.0.0.1 makes the Origin match the Host: the name itself gives it away.
  Connection rebound(r.viewer->address());
  const std::string name = "rebound.example:" + std::to_string(r.viewer->address().port());
  rebound.SetHost(name);
  EXPECT_FALSE(rebound.Upgrade("http://" + name));
  Connection own(r.viewer->address());
  EXPECT_TRUE(own.Upgrade("http://" + r.viewer->address().ToString()));
  Connection local(r.viewer->address());
  local.SetHost("localhost:" + std::to_string(r.viewer->address().port()));
  EXPECT_TRUE(local.Upgrade("http://localhost:" + std::to_string(r.viewer->address().port())));
  EXPECT_EQ(r.viewer->counters().refused, 2u);

  ViewerOptions only_elsewhere;
  only_elsewhere.allow = {net::AddressRange::Parse("10.0.0.0/8").value()};
  Running limited(only_elsewhere);
  ASSERT_TRUE(limited.viewer);
  Connection outside(limited.viewer->address());
  EXPECT_TRUE(outside.Get("/").empty()) << "closed without an answer";
  EXPECT_EQ(limited.viewer->counters().refused, 1u);
}

// Waits until `done` says the viewer's counters are as wanted.
bool WaitForCounters(const Viewer& viewer, const std::function<bool(const ViewerCounters&)>& done) {
  for (int i = 0; i < 300; ++i, std::this_thread::sleep_for(10ms)) {
    if (done(viewer.counters())) return true;
  }
  return false;
}

// `view`'s viewer: its own page drives the player; what is not a command is counted and dropped, and a
// client that sends no Origin (not a browser's page) may watch but not drive.
TEST(Viewer, APageOfItsOwnOriginDrivesThePlayer) {
  PlayerControl player;
  player.Publish({.frame = 7, .frames = 100, .loop_first = 0, .loop_last = 99, .speed = 1, .playing = 0});
  ViewerOptions options;
  options.player = &player;
  Running r(options);
  ASSERT_TRUE(r.viewer);
  Connection page(r.viewer->address());
  ASSERT_TRUE(page.Upgrade("http://" + r.viewer->address().ToString()));
  const json frame = page.Next("frame");
  ASSERT_FALSE(frame.is_null());
  EXPECT_EQ(frame["player"]["frame"], 7);
  EXPECT_EQ(frame["player"]["frames"], 100);
  EXPECT_EQ(frame["player"]["playing"], false);

  ASSERT_TRUE(page.Send(R"({"command":"seek","frame":42})"));
  ASSERT_TRUE(page.Send(R"({"command":"seek","frame":4.2})"));
  ASSERT_TRUE(page.Send("{not json"));
  ASSERT_TRUE(page.Send(R"({"command":"step","by":1,"then":"more"})"));
  ASSERT_TRUE(page.Send(R"({"command":"seek","frame":)" + std::string(300, '1') + "}"));  // over 256 bytes
  ASSERT_TRUE(page.Send(R"({"command":"pause"})"));
  EXPECT_TRUE(WaitForCounters(*r.viewer, [](const ViewerCounters& c) { return c.commands == 2 && c.commands_refused == 4; }))
      << r.viewer->counters().commands << " commands, " << r.viewer->counters().commands_refused << " refused";
  PlayerCommand got;
  ASSERT_TRUE(player.Receive(got));
  EXPECT_EQ(got.kind, PlayerCommand::Kind::kSeek);
  EXPECT_EQ(got.frame, 42);
  ASSERT_TRUE(player.Receive(got));
  EXPECT_EQ(got.kind, PlayerCommand::Kind::kPause);
  EXPECT_FALSE(player.Receive(got));

  Connection no_origin(r.viewer->address());
  ASSERT_TRUE(no_origin.Upgrade());
  ASSERT_FALSE(no_origin.Next("frame").is_null());
  ASSERT_TRUE(no_origin.Send(R"({"command":"play"})"));
  EXPECT_TRUE(WaitForCounters(*r.viewer, [](const ViewerCounters& c) { return c.commands_ignored == 1; }));
  EXPECT_FALSE(player.Receive(got));
  EXPECT_EQ(r.viewer->counters().commands, 2u);
}

// `serve --viewer`'s viewer has no player: a command from its own page changes nothing, the feed says
// there is no player and the source's poses go on arriving.
TEST(Viewer, WithoutAPlayerACommandChangesNothing) {
  Running r;
  ASSERT_TRUE(r.viewer);
  Connection page(r.viewer->address());
  ASSERT_TRUE(page.Upgrade("http://" + r.viewer->address().ToString()));
  json before = page.Next("frame");
  for (int i = 0; i < 200 && !before.is_null() && before["streams"].empty(); ++i) before = page.Next("frame");
  ASSERT_FALSE(before.is_null());
  ASSERT_FALSE(before["streams"].empty());
  EXPECT_TRUE(before["player"].is_null());
  ASSERT_TRUE(page.Send(R"({"command":"pause"})"));
  ASSERT_TRUE(page.Send(R"({"command":"seek","frame":0})"));
  EXPECT_TRUE(WaitForCounters(*r.viewer, [](const ViewerCounters& c) { return c.commands_ignored == 2; }));
  const uint64_t writes = before["streams"][0]["writes"].get<uint64_t>();
  json after = page.Next("frame");
  for (int i = 0; i < 300 && !after.is_null() && after["streams"][0]["writes"].get<uint64_t>() < writes + 20; ++i) after = page.Next("frame");
  ASSERT_FALSE(after.is_null());
  EXPECT_GE(after["streams"][0]["writes"].get<uint64_t>(), writes + 20) << "the source's poses stopped";
  EXPECT_TRUE(after["player"].is_null());
  EXPECT_EQ(r.viewer->counters().commands, 0u);
  EXPECT_EQ(r.viewer->counters().commands_refused, 0u);
}

TEST(Viewer, ConnectionCapsPerHostAndInAll) {
  ConnectionCaps caps(3, 2);
  const net::Endpoint a = *net::Endpoint::Parse("127.0.0.2:1000"), a2 = a.WithPort(1001), a3 = a.WithPort(1002);
  const net::Endpoint b = *net::Endpoint::Parse("127.0.0.1:1000"), c = *net::Endpoint::Parse("[::1]:5");
  int handles[5];
  EXPECT_TRUE(caps.Admit(a));
  caps.Opened(&handles[0], a);
  caps.Opened(&handles[1], a2);  // the same host from another port
  EXPECT_EQ(caps.open_from(a3), 2u);
  EXPECT_FALSE(caps.Admit(a3));  // the host's cap
  EXPECT_TRUE(caps.Admit(b));
  caps.Opened(&handles[2], b);
  EXPECT_FALSE(caps.Admit(c));  // the total cap
  caps.Closed(&handles[0]);
  caps.Closed(&handles[0]);  // twice: ignored
  caps.Closed(&handles[4]);  // never opened: ignored
  EXPECT_EQ(caps.open(), 2u);
  EXPECT_TRUE(caps.Admit(a3));
  EXPECT_TRUE(caps.Admit(c));
}

}  // namespace
}  // namespace animera::viewer
