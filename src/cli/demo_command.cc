// SPDX-License-Identifier: MIT
#include <atomic>
#include <cinttypes>
#include <cstdio>
#include <thread>

#include "base/latency_histogram.h"
#include "cli/args.h"
#include "cli/commands.h"
#include "cli/server_flags.h"
#include "client/subscriber.h"
#include "io/formats.h"
#include "net/udp_socket.h"
#include "server/config.h"
#include "server/server.h"
#include "tools/player.h"
#include "viewer/viewer.h"

namespace animera::cli {
namespace {

std::string Help() {
  return "usage: animera demo [--seconds S] [--capture FILE] [--character NAME] [--FORMAT-out ADDRS...]\n"
    "                    [--viewer [HOST:]PORT | --no-viewer]\n"
    "\n"
    "The whole live path on this machine: a server on loopback, the player streaming a real capture as\n"
    "a live source, and a subscriber whose character differs from the source (names, joint axes, spine\n"
    "length), for about ten seconds with the server's live stats line; then the server's summary and the\n"
    "subscriber's. The web viewer shows it live; the demo prints its address. Exit status 0 when frames\n"
    "flowed end to end.\n"
    "\n"
    "  --seconds S          how long (default 10)\n"
    "  --capture FILE       the source capture (default: CMU 01_01 from Debian's assimp-testmodels)\n"
    "  --character NAME     the subscriber's built-in character: humanik (default), ipi, cmu, unity\n"
    "  --viewer [HOST:]PORT where the web viewer listens (default 127.0.0.1:47880, or any free port when\n"
    "                       that is taken)\n"
    "  --no-viewer          no viewer\n"
    "and, to make an avatar move in an engine with no mocap suit (e.g. --vmc-out for EVMC4U in Unity, VMC4UE\n"
    "or VMCLiveLink in Unreal; docs/vmc.md):\n" + OutputFlagsHelp();
}

constexpr const char* kDefaultCapture = "/usr/share/assimp/models/BVH/01_01.bvh";

}  // namespace

int RunDemo(const std::vector<std::string>& arguments) {
  std::vector<OptionSpec> specs = {{"seconds"}, {"capture"}, {"character"}, {"rig"}, {"viewer"}, {"no-viewer", false}, {"help", false}};
  for (const OptionSpec& spec : OutputFlagSpecs()) specs.push_back(spec);
  Result<Args> args = ParseArgs(arguments, specs);
  if (!args) return Fail(args.message() + " (see animera demo --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", Help().c_str());
    return kExitOk;
  }
  Result<std::optional<double>> seconds_arg = args->GetNumber("seconds");
  if (!seconds_arg) return Fail(seconds_arg.message(), kExitUsage);
  const double seconds = seconds_arg->value_or(10.0);
  const std::string capture_path = args->Get("capture").value_or(kDefaultCapture);
  // --rig is the older spelling of --character.
  const std::string rig = args->Get("character").value_or(args->Get("rig").value_or("humanik"));

  Result<CharacterFile> capture = LoadCharacter(capture_path);
  if (!capture) {
    return Fail(capture.message() + (capture_path == kDefaultCapture ? " (install assimp-testmodels: tools/setup.sh)" : ""),
                kExitFailure);
  }
  if (!capture->motion) return Fail(capture->path + ": has no motion to play (a skeleton without a clip)", kExitFailure);

  // The server, on ephemeral loopback ports so a running server is never in the way.
  server::ServerConfig config = server::DefaultServerConfig();
  config.listeners = server::ServerConfig::EphemeralListeners();
  if (Status s = ApplyOutputFlags(*args, config, "mocap"); !s) return Fail(s.message(), kExitUsage);
  for (const engine::Destination& d : config.destinations) {
    std::printf("demo: sending %s to %s (the %s character)\n", std::string(d.format->name).c_str(), d.address.ToString().c_str(),
                d.character.c_str());
  }
  std::optional<net::Endpoint> viewer_address;
  if (!args->Has("no-viewer")) {
    Result<net::Endpoint> e = viewer::ParseViewerAddress(args->Get("viewer").value_or(std::to_string(viewer::kDefaultViewerPort)));
    if (!e) return Fail("--viewer: " + e.message(), kExitUsage);
    viewer_address = *e;
  }
  server::ServeOptions serve;
  serve.display = true;
  serve.handle_signals = false;
  serve.pose_board = viewer_address.has_value();
  Result<std::unique_ptr<server::Server>> server = server::Server::Start(std::move(config), serve);
  if (!server) return Fail(server.message(), kExitFailure);
  Result<std::unique_ptr<viewer::Viewer>> view = std::unique_ptr<viewer::Viewer>();
  if (viewer_address) {
    viewer::ViewerOptions viewing;
    viewing.address = *viewer_address;
    view = viewer::Viewer::Of(**server, viewing, /*or_any_port=*/!args->Has("viewer"));
    if (!view) return Fail(view.message(), kExitFailure);
    std::printf("demo: the viewer is at %s\n", (*view)->Url().c_str());
  }
  std::thread loop([&] { (*server)->Run(); });
  auto stop_server = [&] {
    (*server)->Stop();
    loop.join();
  };
  std::printf("demo: server on %s (ingress) and %s (subscribers)\n", (*server)->Bound("ingress")[0].ToString().c_str(),
              (*server)->Bound("subscribers")[0].ToString().c_str());

  // The source: the capture played as a live stream, looping.
  std::atomic<bool> stop_player{false};
  tools::PlayOptions play;
  play.server = (*server)->Bound("ingress")[0];
  play.stream = "mocap";
  play.loop = true;
  Result<tools::PlayReport> played = MakeError("not run");
  std::thread player([&] { played = tools::Play(capture->skeleton, *capture->motion, play, &stop_player); });

  // The subscriber: a character unlike the source.
  SubscriptionRequest request;
  request.stream = "mocap";
  request.character = rig;
  Result<client::Subscriber> subscriber = client::Subscriber::Subscribe((*server)->Bound("subscribers")[0], request);
  if (!subscriber) {
    stop_player = true;
    player.join();
    stop_server();
    return Fail("subscribing: " + subscriber.message(), kExitFailure);
  }
  std::printf("demo: %s (%zu joints) <- %s (%zu joints, %zu frames at %.0f fps)\n%s", rig.c_str(),
              subscriber->ack().target_joints.size(), capture_path.c_str(), capture->skeleton.size(),
              capture->motion->frame_count(), 1.0 / capture->motion->frame_time, subscriber->ack().coverage_report.c_str());
  std::fflush(stdout);

  // Watch frames arrive: end-to-end latency from capture to this subscriber.
  LatencyHistogram end_to_end;
  client::TargetFrame frame;
  frame.rotations.reserve(256);
  uint64_t last_sequence = 0, received = 0;
  const uint64_t until = net::MonotonicNowNs() + static_cast<uint64_t>(seconds * 1e9);
  while (net::MonotonicNowNs() < until) {
    if (!subscriber->WaitForFrame(last_sequence, std::chrono::milliseconds(200), frame)) continue;  // newer only
    received += 1;
    last_sequence = frame.sequence;
    if (frame.client_receive_time_ns >= frame.capture_time_ns) end_to_end.Record(frame.client_receive_time_ns - frame.capture_time_ns);
  }
  stop_player = true;
  player.join();
  const client::SubscriberCounters counters = subscriber->counters();
  subscriber = MakeError("closed");  // unsubscribes
  view = std::unique_ptr<viewer::Viewer>();  // before the server it reads from
  stop_server();

  if (!played) return Fail("player: " + played.message(), kExitFailure);
  std::printf("player: %s\n", played->Format().c_str());
  std::printf("subscriber: %" PRIu64 " frames received of %" PRIu64 " sent (%" PRIu64 " seen by this loop)", counters.frames,
              played->frames, received);
  std::printf("; capture to subscriber p50 %.1f us, p99 %.1f us, max %.1f us\n", static_cast<double>(end_to_end.Percentile(0.5)) / 1e3,
              static_cast<double>(end_to_end.Percentile(0.99)) / 1e3, static_cast<double>(end_to_end.max()) / 1e3);
  if (played->frames == 0 || counters.frames < played->frames * 9 / 10) {
    return Fail("frames did not flow end to end", kExitFailure);
  }
  return kExitOk;
}

}  // namespace animera::cli
