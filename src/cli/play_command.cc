// SPDX-License-Identifier: MIT
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "cli/args.h"
#include "cli/commands.h"
#include "cli/retarget_setup.h"
#include "io/formats.h"
#include "net/endpoint.h"
#include "tools/player.h"
#include "protocols/native/messages.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera play FILE [--clip NAME] [--skin NAME] [--to HOST:PORT] [--stream NAME]\n"
    "                    [--fps F | --speed X] [--loop] [--frames N] [--key FILE] [--quiet]\n"
    "\n"
    "Streams a capture (a character file with a clip: BVH, glTF/VRM, FBX) to a server as a live source:\n"
    "announces the skeleton (again about once a second), then sends one SourceFrame per capture frame at\n"
    "the file's frame time, each stamped with its intended time. At the end, or on SIGINT, prints the\n"
    "frames sent, the time taken and how far the send intervals strayed from the intended ones\n"
    "(p50/p99/max). Sends the socket refuses (no server listening) are counted and reported; playing\n"
    "goes on.\n"
    "\n"
    "options:\n"
    "  --clip NAME      which clip of a file with several (glTF animations, FBX takes); default: the first\n"
    "  --skin NAME      which skin of a glTF file with several\n"
    "  --to HOST:PORT   the server's ingress address (default 127.0.0.1:47800)\n"
    "  --stream NAME    the stream name (default: the file name without its extension)\n"
    "  --fps F          play at F frames per second instead of the file's frame time\n"
    "  --speed X        play X times as fast as recorded (0.5: half speed)\n"
    "  --loop           start again from the first frame at the end (the sequence continues)\n"
    "  --frames N       stop after N frames\n"
    "  --key FILE       the server's shared key (animera keygen): every datagram leaves tagged\n"
    "  --spin-us N      spin this long before each frame instead of sleeping (default 200)\n"
    "  --quiet          print nothing but errors\n";

}  // namespace

int RunPlay(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"clip"}, {"skin"}, {"to"}, {"stream"}, {"fps"}, {"speed"}, {"loop", false},
                                            {"frames"}, {"quiet", false}, {"spin-us"}, {"key"}, {"help", false}});
  if (!args) return Fail(args.message() + " (see animera play --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  if (args->positional.size() != 1) {
    return Fail(args->positional.empty() ? "play needs a capture file (see animera play --help)"
                                         : "unexpected argument '" + args->positional[1] + "'",
                kExitUsage);
  }
  const std::string file = args->positional[0];
  tools::PlayOptions options;
  Result<net::Endpoint> to = net::Endpoint::Parse(
      args->Get("to").value_or("127.0.0.1:" + std::to_string(native::kDefaultIngressPort)));
  if (!to) return Fail("--to: " + to.message(), kExitUsage);
  options.server = *to;
  options.stream = args->Get("stream").value_or(std::filesystem::path(file).stem().string());
  if (options.stream.empty()) return Fail("--stream: the stream name is empty", kExitUsage);
  if (args->Has("fps") && args->Has("speed")) return Fail("give --fps or --speed, not both", kExitUsage);
  Result<std::optional<double>> fps = args->GetNumber("fps");
  Result<std::optional<double>> speed = args->GetNumber("speed");
  Result<std::optional<double>> frames = args->GetNumber("frames");
  Result<std::optional<double>> spin = args->GetNumber("spin-us");
  for (const auto* n : {&fps, &speed, &frames, &spin}) {
    if (!*n) return Fail(n->message(), kExitUsage);
  }
  if (fps->has_value() && !(**fps > 0)) return Fail("--fps must be positive", kExitUsage);
  if (speed->has_value() && !(**speed > 0)) return Fail("--speed must be positive", kExitUsage);
  if (frames->has_value() && (!(**frames >= 1) || std::floor(**frames) != **frames)) {
    return Fail("--frames expects a whole number of frames, at least 1", kExitUsage);
  }
  options.fps = fps->value_or(0);
  options.speed = speed->value_or(1);
  options.max_frames = static_cast<uint64_t>(frames->value_or(0));
  options.loop = args->Has("loop");
  Result<std::optional<SharedKey>> key = KeyOption(*args);
  if (!key) return Fail(key.message(), kExitFailure);
  options.key = *key;
  if (spin->has_value()) {
    if (!(**spin >= 0 && **spin <= 1e6)) return Fail("--spin-us must be between 0 and 1000000", kExitUsage);
    options.spin_ns = static_cast<uint64_t>(**spin * 1e3);
  }
  const bool quiet = args->Has("quiet");

  Result<CharacterFile> capture = LoadClip(file, args->Get("clip").value_or(""), args->Get("skin").value_or(""));
  if (!capture) return Fail(capture.message(), kExitFailure);
  if (!capture->motion) return Fail(capture->path + ": has no motion to play (a skeleton without a clip)", kExitFailure);
  for (const std::string& w : capture->warnings) std::fprintf(stderr, "animera: warning: %s\n", w.c_str());
  if (!quiet) {
    std::printf("play: %s (%zu joints, %zu frames at %.4g fps) to %s as stream '%s'\n", file.c_str(),
                capture->skeleton.size(), capture->motion->frame_count(), 1.0 / capture->motion->frame_time,
                options.server.ToString().c_str(), options.stream.c_str());
    std::fflush(stdout);
  }
  const std::atomic<bool>* stop = tools::StopOnSignals();
  Result<tools::PlayReport> report = tools::Play(capture->skeleton, *capture->motion, options, stop);
  if (!report) return Fail(report.message(), kExitFailure);
  if (!quiet) std::printf("play: %s\n", report->Format().c_str());
  return kExitOk;
}

}  // namespace animera::cli
