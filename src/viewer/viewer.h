// SPDX-License-Identifier: MIT
//
// The web viewer: an HTTP and WebSocket server (libwebsockets) on a thread of its own that serves a
// page drawing each stream's source skeleton and each output's target character, live, with the
// server's stats and each target's coverage and fidelity (viewer/view_model.h).
//
// It is one more consumer of poses and never makes the frame path wait: at its own rate (60 Hz) it
// copies the latest poses out of the engine's pose board (engine/pose_board.h, a seqlock per track)
// and composes one frame message for every page. A page whose connection has not taken the previous
// message yet skips to the newest one when it can: nothing queues. It is read-only unless it is given
// a player to drive (`view`): then a page of its own origin may send the player commands
// (viewer/player_commands.h), and the frame message says where the player is; nothing else a page
// sends is acted on. It serves the poses, the joint names, the coverage reports and the stats, never
// the configuration. WebSocket upgrades from another origin are refused (a web page elsewhere
// cannot read the poses through a browser), and so is any connection from an address outside `allow`.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "base/player_control.h"
#include "base/result.h"
#include "engine/pose_board.h"
#include "net/address_range.h"
#include "net/endpoint.h"
#include "protocols/control.h"
#include "server/server.h"

namespace animera::viewer {

inline constexpr uint16_t kDefaultViewerPort = 47880;

// "PORT" (on 127.0.0.1), "HOST:PORT" or "[V6]:PORT"; a numeric host.
Result<net::Endpoint> ParseViewerAddress(std::string_view text);

struct ViewerOptions {
  net::Endpoint address = net::Endpoint::LoopbackV4(kDefaultViewerPort);  // TCP; port 0: any free port
  std::string three_dir = ANIMERA_THREE_DIR;  // Debian's libjs-three, served under /three/
  std::vector<net::AddressRange> allow;       // who may connect; empty: anyone who can reach the address
  // Character files the page may draw (glTF, GLB, VRM: a mesh skinned by the live pose), by the name
  // the configuration gives the character; each is served read-only under /characters/NAME, and
  // beside a .gltf, .glb or .vrm the files its buffers and images name under /characters/NAME/URI
  // (viewer/http_files.h). No other file on disk is reachable: requests are looked up, never read as paths.
  std::vector<std::pair<std::string, std::string>> character_files;  // name, path
  // The same for the source actors of streams played from a file (`view`), by stream name, under
  // /streams/NAME.
  std::vector<std::pair<std::string, std::string>> stream_files;  // stream, path
  double rate_hz = 60;                        // frame messages per second
  // Connections held at once, in all and from one address; more are closed as they come. Lowered to
  // half the process's open-file limit when that is smaller.
  uint32_t max_connections = 256;
  uint32_t max_connections_per_host = 16;
  // Not null: the player feeding the server (`view`), which must outlive the viewer; pages may drive
  // it. Null (`serve --viewer`): whatever a page sends is ignored.
  PlayerControl* player = nullptr;
  FILE* log = stderr;
};

struct ViewerCounters {
  uint64_t ticks = 0;            // frame messages composed
  uint64_t frames_sent = 0;      // frame messages written to pages
  uint64_t frames_skipped = 0;   // frame messages a page was not ready for, replaced by a newer one
  uint64_t refused = 0;          // connections refused (address not allowed, or a foreign origin)
  uint64_t over_caps = 0;        // connections closed as they came: max_connections or the per-host cap reached
  uint64_t commands = 0;         // player commands handed to the player
  uint64_t commands_refused = 0; // messages to a player that are not a command (player_commands.h), dropped
  uint64_t commands_ignored = 0; // messages with no player to drive, from a connection without the page's
                                 // Origin, or while the player's ring was full, dropped
  uint32_t pages = 0;            // WebSocket connections open now
};

class Viewer {
 public:
  // Listens and starts the viewer's thread. `board` must outlive the viewer; `stats` is called on the
  // viewer's thread (Server::LatestStats is thread-safe).
  static Result<std::unique_ptr<Viewer>> Start(const engine::PoseBoard& board, std::function<StatsInfo()> stats, ViewerOptions options);
  // The viewer of a server started with ServeOptions::pose_board (which must outlive it), showing its
  // LatestStats. `or_any_port`: when the address's port is taken, any free one.
  static Result<std::unique_ptr<Viewer>> Of(const server::Server& server, ViewerOptions options, bool or_any_port = false);
  ~Viewer();  // stops the thread and closes every connection

  const net::Endpoint& address() const;  // with the real port
  std::string Url() const;                // http://HOST:PORT/
  ViewerCounters counters() const;        // thread-safe

  struct State;  // in viewer.cc

 private:
  explicit Viewer(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace animera::viewer
