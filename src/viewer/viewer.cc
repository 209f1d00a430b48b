// SPDX-License-Identifier: MIT
#include "viewer/viewer.h"

#include <libwebsockets.h>
#include <sys/ioctl.h>

#include <sys/resource.h>
#include <sys/socket.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstring>
#include <mutex>
#include <thread>

#include "viewer/connection_caps.h"
#include "viewer/contact_markers.h"
#include "viewer/http_files.h"
#include "viewer/player_commands.h"
#include "viewer/view_model.h"

namespace animera::viewer {

Result<net::Endpoint> ParseViewerAddress(std::string_view text) {
  const bool digits = !text.empty() && std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (digits) {
    unsigned port = 0;
    std::from_chars(text.data(), text.data() + text.size(), port);
    if (port > 65535) return MakeError("viewer port " + std::string(text) + " is out of range");
    return net::Endpoint::LoopbackV4(static_cast<uint16_t>(port));
  }
  Result<net::Endpoint> e = net::Endpoint::Parse(text);
  if (!e) return MakeError("viewer address: " + e.message());
  return e;
}

namespace {

// A message for every page, with the room libwebsockets writes its frame header into before it.
struct Message {
  std::vector<unsigned char> bytes;
  size_t size = 0;
  uint64_t serial = 0;  // 0: none yet
  void Set(const std::string& text) {
    bytes.resize(LWS_PRE + text.size());
    std::memcpy(bytes.data() + LWS_PRE, text.data(), text.size());
    size = text.size();
    ++serial;
  }
};

// Per WebSocket connection (libwebsockets allocates it zeroed): the serial of what it last took, and
// whether it may drive the player (a browser's page of our origin, with a player to drive).
struct Page {
  uint64_t scene, stats, frame;
  bool may_command;
};

// The address without its port, as libwebsockets' `iface` takes it.
std::string HostOf(const net::Endpoint& e) {
  std::string text = e.ToString();
  text = text.substr(0, text.rfind(':'));
  if (!text.empty() && text.front() == '[') text = text.substr(1, text.size() - 2);
  return text;
}

std::string Header(lws* wsi, lws_token_indexes token) {
  const int n = lws_hdr_total_length(wsi, token);
  if (n <= 0) return {};
  std::string value(static_cast<size_t>(n) + 1, '\0');
  lws_hdr_copy(wsi, value.data(), n + 1, token);
  value.resize(static_cast<size_t>(n));
  return value;
}

// A Host header naming this machine: "localhost", 127.x.y.z or [::1], with or without a port. A page
// reached under any other name on a loopback viewer came through a DNS name rebound to 127.0.0.1.
bool IsLoopbackHost(std::string_view host) {
  std::string_view name = host;
  if (name.starts_with('[')) {
    name = name.substr(1, name.find(']') == std::string_view::npos ? name.size() : name.find(']') - 1);
  } else if (const size_t colon = name.rfind(':'); colon != std::string_view::npos) {
    name = name.substr(0, colon);
  }
  return name == "localhost" || name.starts_with("127.") || name == "::1";
}

}  // namespace

struct Viewer::State {
  const engine::PoseBoard* board = nullptr;
  std::function<StatsInfo()> stats;
  ViewerOptions options;
  ServedFiles files;
  net::Endpoint bound;
  std::string iface, three_origin;
  lws_protocols protocols[3]{};
  lws_http_mount three_mount{};
  lws_context* context = nullptr;
  std::thread thread;
  std::atomic<bool> stopping{false};
  struct Timer {
    lws_sorted_usec_list_t sul;  // first: the callback's pointer is the Timer's
    State* state;
  } timer{};
  lws_usec_t interval_us = 16'667;

  Message scene_message, stats_message, frame_message;
  std::shared_ptr<const engine::ObservedScene> scene;
  std::vector<std::vector<MappedBone>> bones;  // per output of `scene`
  std::vector<WorldPose> stream_poses, target_poses;
  std::vector<uint64_t> stream_writes, target_writes;
  std::vector<std::vector<std::optional<float>>> fidelity;
  std::vector<FootMarkers> feet;  // per output of `scene`; shown for those with contacts on
  std::vector<Quat> rotations;
  StatsInfo previous_stats;
  bool have_stats = false;
  PlayerPosition player_position;  // the player's, as last read whole

  ConnectionCaps caps{0, 0};
  std::atomic<uint64_t> ticks{0}, frames_sent{0}, frames_skipped{0}, refused{0}, over_caps{0};
  std::atomic<uint64_t> commands{0}, commands_refused{0}, commands_ignored{0};
  std::atomic<uint32_t> pages{0};

  void Tick();
  void ComposeScene();
  void ReadFeet(const engine::ObservedOutput& o, FootMarkers& shown) const;
  int SendNext(lws* wsi, Page& page);
  void Command(lws* wsi, const Page& page, std::string_view text);
};

void Viewer::State::ComposeScene() {
  bones.clear();
  stream_poses.assign(scene->streams.size(), {});
  stream_writes.assign(scene->streams.size(), 0);
  target_poses.assign(scene->outputs.size(), {});
  target_writes.assign(scene->outputs.size(), 0);
  fidelity.assign(scene->outputs.size(), {});
  feet.assign(scene->outputs.size(), {});
  for (const engine::ObservedOutput& o : scene->outputs) {
    const auto s = std::find_if(scene->streams.begin(), scene->streams.end(), [&](const engine::ObservedStream& x) { return x.name == o.stream; });
    bones.push_back(s == scene->streams.end() ? std::vector<MappedBone>{} : MappedBones(*s->skeleton, *o.target, o.coverage));
  }
  scene_message.Set(SceneMessage(*scene, options.character_files, options.stream_files));
}

// An output's planted feet as the engine last wrote them; a copy a write kept overlapping keeps what was shown.
void Viewer::State::ReadFeet(const engine::ObservedOutput& o, FootMarkers& shown) const {
  engine::ObservedFeet observed;
  if (o.contacts && o.contacts->Read(observed)) shown = DisplayFeet(observed, o.target_axes);
}

void Viewer::State::Tick() {
  std::shared_ptr<const engine::ObservedScene> now = board->Scene();
  if (!scene || now->version != scene->version) {
    scene = std::move(now);
    ComposeScene();
  }
  // Each pose as the engine last wrote it; a pose never written yet (or a copy a write kept
  // overlapping, at most a tick late) keeps what was shown, or the rest pose at first.
  Vec3 root(0.0f);
  for (size_t i = 0; i < scene->streams.size(); ++i) {
    const engine::ObservedStream& s = scene->streams[i];
    if (s.track->Read(rotations, root, stream_writes[i])) {
      ComputeWorldPose(*s.skeleton, s.skeleton->axes(), rotations, 0, root, stream_poses[i]);
    } else if (stream_poses[i].positions.empty()) {
      ComputeWorldPose(*s.skeleton, s.skeleton->axes(), {}, -1, root, stream_poses[i]);
    }
  }
  for (size_t i = 0; i < scene->outputs.size(); ++i) {
    const engine::ObservedOutput& o = scene->outputs[i];
    if (o.track->Read(rotations, root, target_writes[i])) {
      ComputeWorldPose(*o.target, o.target_axes, rotations, o.root_joint, root, target_poses[i]);
    } else if (target_poses[i].positions.empty()) {
      ComputeWorldPose(*o.target, o.target_axes, {}, -1, root, target_poses[i]);
    }
    ReadFeet(o, feet[i]);
    fidelity[i].assign(o.target->size(), std::nullopt);
    for (size_t k = 0; k < scene->streams.size(); ++k) {
      if (scene->streams[k].name == o.stream) fidelity[i] = BoneAngles(stream_poses[k], target_poses[i], bones[i], o.target->size());
    }
  }
  std::vector<std::string> ids;
  std::vector<PoseView> streams, targets;
  for (size_t i = 0; i < scene->streams.size(); ++i) streams.push_back({scene->streams[i].name, stream_writes[i], &stream_poses[i], nullptr});
  for (size_t i = 0; i < scene->outputs.size(); ++i) ids.push_back(std::to_string(scene->outputs[i].id));
  for (size_t i = 0; i < scene->outputs.size(); ++i) targets.push_back({ids[i], target_writes[i], &target_poses[i], &fidelity[i], scene->outputs[i].contacts ? &feet[i] : nullptr});
  const uint64_t tick = ticks.fetch_add(1, std::memory_order_relaxed) + 1;
  if (options.player) options.player->Read(player_position);  // a read a write kept overlapping keeps the last
  frame_message.Set(FrameMessage(tick, streams, targets, options.player ? PlayerJson(player_position) : "null"));

  if (stats) {
    StatsInfo latest = stats();
    if (latest.uptime_ns != 0 && (!have_stats || latest.uptime_ns != previous_stats.uptime_ns)) {
      const double seconds = have_stats && latest.uptime_ns > previous_stats.uptime_ns
                                 ? static_cast<double>(latest.uptime_ns - previous_stats.uptime_ns) * 1e-9
                                 : 0.0;
      stats_message.Set(StatsMessage(latest, previous_stats, seconds));
      previous_stats = std::move(latest);
      have_stats = true;
    }
  }
  lws_callback_on_writable_all_protocol(context, &protocols[1]);
}

int Viewer::State::SendNext(lws* wsi, Page& page) {
  // One write per writable callback (libwebsockets' rule): the scene first, then the stats, then the
  // newest frame. Frames composed while this page could not take them are skipped, not queued: a
  // connection whose socket still holds kMaxQueuedBytes unsent is passed over until the next tick.
  constexpr int kMaxQueuedBytes = 64 * 1024;
  Message* message = nullptr;
  uint64_t* taken = nullptr;
  if (page.scene != scene_message.serial) {
    message = &scene_message, taken = &page.scene;
  } else if (page.stats != stats_message.serial) {
    message = &stats_message, taken = &page.stats;
  } else if (page.frame != frame_message.serial) {
    const uint64_t missed = page.frame == 0 ? 0 : frame_message.serial - page.frame - 1;
    int queued = 0;
    if (ioctl(lws_get_socket_fd(wsi), TIOCOUTQ, &queued) == 0 && queued > kMaxQueuedBytes) {
      frames_skipped.fetch_add(missed + 1, std::memory_order_relaxed);
      page.frame = frame_message.serial;
      return 0;
    }
    frames_skipped.fetch_add(missed, std::memory_order_relaxed);
    message = &frame_message, taken = &page.frame;
    frames_sent.fetch_add(1, std::memory_order_relaxed);
  }
  if (message == nullptr) return 0;
  const int n = lws_write(wsi, message->bytes.data() + LWS_PRE, message->size, LWS_WRITE_TEXT);
  if (n < static_cast<int>(message->size)) return -1;
  *taken = message->serial;
  if (page.scene != scene_message.serial || page.stats != stats_message.serial || page.frame != frame_message.serial) {
    lws_callback_on_writable(wsi);
  }
  return 0;
}

void Viewer::State::Command(lws* wsi, const Page& page, std::string_view text) {
  const bool one_text_message = !lws_frame_is_binary(wsi) && lws_is_first_fragment(wsi);
  switch (HandToPlayer(page.may_command ? options.player : nullptr, one_text_message, text)) {
    case CommandOutcome::kTaken: commands.fetch_add(1, std::memory_order_relaxed); break;
    case CommandOutcome::kRefused: commands_refused.fetch_add(1, std::memory_order_relaxed); break;
    case CommandOutcome::kIgnored: commands_ignored.fetch_add(1, std::memory_order_relaxed); break;
  }
}

namespace {

Viewer::State& StateOf(lws* wsi) { return *static_cast<Viewer::State*>(lws_context_user(lws_get_context(wsi))); }

int HttpCallback(lws* wsi, lws_callback_reasons reason, void* user, void* in, size_t len) {
  auto* transfer = static_cast<HttpTransfer*>(user);
  switch (reason) {
    case LWS_CALLBACK_FILTER_NETWORK_CONNECTION: {
      Viewer::State& state = StateOf(wsi);
      const auto* args = static_cast<const lws_filter_network_conn_args*>(user);
      const net::Endpoint peer = net::Endpoint::FromSockaddr(reinterpret_cast<const sockaddr*>(&args->cli_addr), args->clilen);
      if (!state.options.allow.empty() && !net::Allowed(state.options.allow, peer)) {
        state.refused.fetch_add(1, std::memory_order_relaxed);
        return 1;
      }
      if (state.caps.Admit(peer)) return 0;
      state.over_caps.fetch_add(1, std::memory_order_relaxed);
      return 1;
    }
    case LWS_CALLBACK_SERVER_NEW_CLIENT_INSTANTIATED: {
      sockaddr_storage address{};
      socklen_t length = sizeof address;
      if (getpeername(lws_get_socket_fd(wsi), reinterpret_cast<sockaddr*>(&address), &length) != 0) return 0;
      StateOf(wsi).caps.Opened(wsi, net::Endpoint::FromSockaddr(reinterpret_cast<const sockaddr*>(&address), length));
      return 0;
    }
    case LWS_CALLBACK_WSI_DESTROY: StateOf(wsi).caps.Closed(wsi); return 0;
    case LWS_CALLBACK_HTTP:
      // Only the page's own files and the files the viewer was given; /three/ is a file mount onto the three.js package.
      return AnswerHttpRequest(wsi, *transfer, std::string_view(static_cast<const char*>(in), len), StateOf(wsi).files);
    case LWS_CALLBACK_HTTP_WRITEABLE:
      if (transfer == nullptr || transfer->file == nullptr) break;
      return SendHttpPiece(wsi, *transfer);
    default: break;
  }
  return lws_callback_http_dummy(wsi, reason, user, in, len);
}

int PageCallback(lws* wsi, lws_callback_reasons reason, void* user, void* in, size_t len) {
  auto* page = static_cast<Page*>(user);
  switch (reason) {
    case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION: {
      // A browser names the page that opens a WebSocket; only our own page (same host and port) may,
      // and on loopback only under a loopback name.
      Viewer::State& state = StateOf(wsi);
      const std::string origin = Header(wsi, WSI_TOKEN_ORIGIN);
      const std::string host = Header(wsi, WSI_TOKEN_HOST);
      const bool same_origin = origin.empty() || origin == "http://" + host;
      if (same_origin && (!state.bound.is_loopback() || IsLoopbackHost(host))) return 0;
      state.refused.fetch_add(1, std::memory_order_relaxed);
      return 1;
    }
    case LWS_CALLBACK_ESTABLISHED:
      // The Origin was checked when the connection was filtered; a client that sends none (not a
      // browser's page) may watch but not drive.
      *page = Page{0, 0, 0, StateOf(wsi).options.player != nullptr && !Header(wsi, WSI_TOKEN_ORIGIN).empty()};
      StateOf(wsi).pages.fetch_add(1, std::memory_order_relaxed);
      lws_callback_on_writable(wsi);
      return 0;
    case LWS_CALLBACK_CLOSED: StateOf(wsi).pages.fetch_sub(1, std::memory_order_relaxed); return 0;
    case LWS_CALLBACK_SERVER_WRITEABLE: return StateOf(wsi).SendNext(wsi, *page);
    case LWS_CALLBACK_RECEIVE:
      // A command fits one receive; a longer message comes in pieces and is refused once, at its last.
      if (lws_is_final_fragment(wsi) && lws_remaining_packet_payload(wsi) == 0) {
        StateOf(wsi).Command(wsi, *page, std::string_view(static_cast<const char*>(in), len));
      }
      return 0;
    default: break;
  }
  (void)in, (void)len;
  return 0;
}

void OnTimer(lws_sorted_usec_list_t* sul) {
  Viewer::State& state = *reinterpret_cast<Viewer::State::Timer*>(sul)->state;
  if (state.stopping.load(std::memory_order_relaxed)) return;
  state.Tick();
  lws_sul_schedule(state.context, 0, sul, OnTimer, state.interval_us);
}

// libwebsockets' own messages, at most kLogBurst in any kLogWindow: a flood of failing connections
// must not become a flood of log lines. The count left out is given with the next line let through.
void LogLine(int level, const char* line) {
  (void)level;
  constexpr int kLogBurst = 10;
  constexpr std::chrono::seconds kLogWindow{10};
  static std::mutex mutex;
  static std::chrono::steady_clock::time_point window_start;
  static int in_window = 0;
  static uint64_t left_out = 0;
  const std::lock_guard lock(mutex);
  const auto now = std::chrono::steady_clock::now();
  if (now - window_start >= kLogWindow) window_start = now, in_window = 0;
  if (in_window++ >= kLogBurst) {
    ++left_out;
    return;
  }
  if (left_out != 0) {
    std::fprintf(stderr, "animera viewer: libwebsockets: (%llu more messages left out)\n", static_cast<unsigned long long>(left_out));
    left_out = 0;
  }
  std::fprintf(stderr, "animera viewer: libwebsockets: %s", line);
}

// The connections the viewer may hold: the options' caps, within what the process may open (its other
// sockets and files need room too).
uint32_t ConnectionLimit(uint32_t wanted) {
  rlimit files{};
  if (getrlimit(RLIMIT_NOFILE, &files) != 0 || files.rlim_cur == RLIM_INFINITY) return wanted;
  const rlim_t spare = files.rlim_cur > 128 ? files.rlim_cur / 2 : 16;
  return static_cast<uint32_t>(std::min<rlim_t>(wanted, spare));
}

}  // namespace

Result<std::unique_ptr<Viewer>> Viewer::Start(const engine::PoseBoard& board, std::function<StatsInfo()> stats, ViewerOptions options) {
  auto state = std::make_unique<State>();
  State& s = *state;
  s.board = &board;
  s.stats = std::move(stats);
  s.options = std::move(options);
  s.files = ServedFiles::Of(s.options, s.options.log);
  if (s.options.rate_hz > 0) s.interval_us = static_cast<lws_usec_t>(1e6 / s.options.rate_hz);
  s.iface = HostOf(s.options.address);
  s.three_origin = s.options.three_dir;
  s.protocols[0] = {"http", HttpCallback, sizeof(HttpTransfer), 0, 0, nullptr, 0};
  s.protocols[1] = {"animera-viewer", PageCallback, sizeof(Page), 1024, 0, nullptr, 0};
  s.three_mount.mountpoint = "/three";
  s.three_mount.mountpoint_len = 6;
  s.three_mount.origin = s.three_origin.c_str();
  s.three_mount.origin_protocol = LWSMPRO_FILE;

  // Quiet while listening: a port in use is reported once, below, in our words.
  lws_set_log_level(0, LogLine);
  const uint32_t connections = ConnectionLimit(s.options.max_connections);
  s.caps = ConnectionCaps(connections, std::min(connections, s.options.max_connections_per_host));
  lws_context_creation_info info{};
  info.fd_limit_per_thread = connections + 8;  // and the listening sockets and libwebsockets' cancel pipe
  info.max_http_header_pool2 = connections;    // every admitted connection can be read at once
  info.timeout_secs_ah_idle = 5;
  info.port = s.options.address.port();
  info.iface = s.iface.c_str();
  info.protocols = s.protocols;
  info.mounts = &s.three_mount;
  info.user = &s;
  info.options = LWS_SERVER_OPTION_FAIL_UPON_UNABLE_TO_BIND | (s.options.address.is_v4() ? LWS_SERVER_OPTION_DISABLE_IPV6 : 0);
  s.context = lws_create_context(&info);
  lws_set_log_level(LLL_ERR, LogLine);
  if (s.context == nullptr) return MakeError("viewer: cannot listen on " + s.options.address.ToString() + " (in use, or not an address of this machine)");
  lws_vhost* vhost = lws_get_vhost_by_name(s.context, "default");
  const int port = vhost != nullptr ? lws_get_vhost_listen_port(vhost) : -1;
  if (port <= 0) {
    lws_context_destroy(s.context);
    return MakeError("viewer: no listening port on " + s.options.address.ToString());
  }
  s.bound = s.options.address.WithPort(static_cast<uint16_t>(port));
  if (!s.bound.is_loopback() && s.options.allow.empty() && s.options.log != nullptr) {
    std::fprintf(s.options.log,
                 "animera viewer: warning: viewer %s is reachable beyond this machine and any host may watch the poses and stats; "
                 "limit who with `allow subscribers` (docs/server.md, Security)\n",
                 s.bound.ToString().c_str());
  }
  s.timer.state = &s;
  lws_sul_schedule(s.context, 0, &s.timer.sul, OnTimer, 1);
  s.thread = std::thread([&s] {
    while (!s.stopping.load(std::memory_order_relaxed)) lws_service(s.context, 0);
  });
  return std::unique_ptr<Viewer>(new Viewer(std::move(state)));
}

Result<std::unique_ptr<Viewer>> Viewer::Of(const server::Server& server, ViewerOptions options, bool or_any_port) {
  if (server.poses() == nullptr) return MakeError("viewer: the server was started without a pose board");
  const server::Server* s = &server;
  const auto stats = [s] { return s->LatestStats(); };
  Result<std::unique_ptr<Viewer>> viewer = Start(*server.poses(), stats, options);
  if (viewer || !or_any_port) return viewer;
  options.address = options.address.WithPort(0);
  return Start(*server.poses(), stats, options);
}

Viewer::Viewer(std::unique_ptr<State> state) : state_(std::move(state)) {}

Viewer::~Viewer() {
  state_->stopping.store(true, std::memory_order_relaxed);
  lws_cancel_service(state_->context);
  state_->thread.join();
  lws_context_destroy(state_->context);
}

const net::Endpoint& Viewer::address() const { return state_->bound; }

std::string Viewer::Url() const { return "http://" + state_->bound.ToString() + "/"; }

ViewerCounters Viewer::counters() const {
  const State& s = *state_;
  return {s.ticks.load(std::memory_order_relaxed), s.frames_sent.load(std::memory_order_relaxed),
          s.frames_skipped.load(std::memory_order_relaxed), s.refused.load(std::memory_order_relaxed),
          s.over_caps.load(std::memory_order_relaxed), s.commands.load(std::memory_order_relaxed),
          s.commands_refused.load(std::memory_order_relaxed), s.commands_ignored.load(std::memory_order_relaxed),
          s.pages.load(std::memory_order_relaxed)};
}

}  // namespace animera::viewer
