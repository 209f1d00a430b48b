// SPDX-License-Identifier: MIT
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "cli/args.h"
#include "cli/commands.h"
#include "cli/retarget_setup.h"
#include "contacts/contact_clip.h"
#include "io/formats.h"
#include "net/endpoint.h"
#include "emulators/emulator.h"
#include "protocols/native/messages.h"
#include "rig/retarget_clip.h"
#include "tools/player.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera play FILE [--clip NAME] [--skin NAME] [--to HOST:PORT[,HOST:PORT...]] [--stream NAME]\n"
    "                    [--fps F | --speed X] [--loop] [--frames N] [--key FILE] [--quiet]\n"
    "       animera play FILE --as SYSTEM [--actor NAME] [--actor-id N] [--from HOST:PORT] [--to HOST:PORT]\n"
    "                    [retarget options] [--fps F | --speed X] [--loop] [--frames N] [--quiet]\n"
    "\n"
    "Streams a capture (a character file with a clip: BVH, glTF/VRM, FBX) to a server as a live source:\n"
    "announces the skeleton (again about once a second), then sends one SourceFrame per capture frame at\n"
    "the file's frame time, each stamped with its intended time. At the end, or on SIGINT, prints the\n"
    "frames sent, the time taken and how far the send intervals strayed from the intended ones\n"
    "(p50/p99/max). Sends the socket refuses (no server listening) are counted and reported; playing\n"
    "goes on.\n"
    "\n"
    "With --as, plays the capture as that mocap system's software would stream it: retargeted onto the\n"
    "system's skeleton (the built-in character of the same name), in its own protocol, to its default\n"
    "port unless --to says otherwise (docs/suits.md). Systems: %s.\n"
    "\n"
    "options:\n"
    "  --clip NAME      which clip of a file with several (glTF animations, FBX takes); default: the first\n"
    "  --skin NAME      which skin of a glTF file with several\n"
    "  --to HOST:PORT   the server's ingress address (default 127.0.0.1:47800); several, comma-separated:\n"
    "                   the same datagrams to each, as one source (not with --as)\n"
    "  --stream NAME    the stream name (default: the file name without its extension)\n"
    "  --fps F          play at F frames per second instead of the file's frame time\n"
    "  --speed X        play X times as fast as recorded (0.5: half speed)\n"
    "  --loop           start again from the first frame at the end (the sequence continues)\n"
    "  --frames N       stop after N frames\n"
    "  --key FILE       the server's shared key (animera keygen): every datagram leaves tagged\n"
    "  --as SYSTEM      stream as this system does (see above); --stream and --key do not apply\n"
    "  --actor NAME     --as: the performer's name, where the protocol carries one (default Actor)\n"
    "  --actor-id N     --as: the performer's number (character id, skeleton id, avatar index; default 0)\n"
    "  --from HOST:PORT --as: the socket's own address (a NatNet server's command port)\n"
    "  --spin-us N      spin this long before each frame instead of sleeping (default 200)\n"
    "  --quiet          print nothing but errors\n";

}  // namespace

int RunPlay(const std::vector<std::string>& arguments) {
  std::vector<OptionSpec> specs = {{"clip"},  {"skin"},   {"to"},    {"stream"},   {"fps"},   {"speed"},
                                    {"loop", false}, {"frames"}, {"quiet", false}, {"spin-us"}, {"key"}, {"as"},
                                    {"actor"}, {"actor-id"}, {"from"}, {"help", false}};
  for (OptionSpec& spec : RetargetOptionSpecs()) specs.push_back(std::move(spec));
  Result<Args> args = ParseArgs(arguments, specs);
  if (!args) return Fail(args.message() + " (see animera play --help)", kExitUsage);
  if (args->Has("help")) {
    std::string systems;
    for (const emulators::EmulatorKind& k : emulators::EmulatorKinds()) systems += (systems.empty() ? "" : ", ") + std::string(k.name);
    std::printf(kHelp, systems.c_str());
    std::printf("\nretarget options (--as):\n%s", RetargetOptionsHelp().c_str());
    return kExitOk;
  }
  if (args->positional.size() != 1) {
    return Fail(args->positional.empty() ? "play needs a capture file (see animera play --help)"
                                         : "unexpected argument '" + args->positional[1] + "'",
                kExitUsage);
  }
  const std::string file = args->positional[0];
  tools::PlayOptions options;
  const emulators::EmulatorKind* system = nullptr;
  if (args->Has("as")) {
    Result<const emulators::EmulatorKind*> found = emulators::FindEmulator(*args->Get("as"));
    if (!found) return Fail("--as: " + found.message(), kExitUsage);
    system = *found;
    for (const char* native_only : {"stream", "key"}) {
      if (args->Has(native_only)) return Fail(std::string("--") + native_only + " does not apply with --as", kExitUsage);
    }
  } else {
    for (const char* system_only : {"actor", "actor-id", "from", "map", "preset", "no-align", "source-axes", "target-axes",
                                    "root-scale", "isa"}) {
      if (args->Has(system_only)) return Fail(std::string("--") + system_only + " needs --as", kExitUsage);
    }
  }
  const uint16_t default_port = system ? system->default_port : native::kDefaultIngressPort;
  // --to A,B,...: the first is the server, the rest get the same datagrams (tools::PlayOptions::also_to).
  const std::vector<std::string> servers = SplitCommas(args->Get("to").value_or("127.0.0.1"));
  if (servers.empty()) return Fail("--to: no address", kExitUsage);
  if (system != nullptr && servers.size() > 1) return Fail("--to: an emulated system plays to one server", kExitUsage);
  for (size_t i = 0; i < servers.size(); ++i) {
    Result<net::Endpoint> to = net::Endpoint::Parse(servers[i], default_port);
    if (!to) return Fail("--to: " + to.message(), kExitUsage);
    if (i == 0) {
      options.server = *to;
    } else {
      options.also_to.push_back(*to);
    }
  }
  if (args->Has("from")) {
    Result<net::Endpoint> from = net::Endpoint::Parse(*args->Get("from"));
    if (!from) return Fail("--from: " + from.message(), kExitUsage);
    options.bind = *from;
  }
  emulators::Actor actor;
  actor.name = args->Get("actor").value_or(actor.name);
  if (actor.name.empty()) return Fail("--actor: the name is empty", kExitUsage);
  Result<std::optional<double>> actor_id = args->GetNumber("actor-id");
  if (!actor_id) return Fail(actor_id.message(), kExitUsage);
  if (actor_id->has_value()) {
    if (!(**actor_id >= 0 && **actor_id <= 65535) || std::floor(**actor_id) != **actor_id) {
      return Fail("--actor-id expects a whole number from 0 to 65535", kExitUsage);
    }
    actor.id = static_cast<uint32_t>(**actor_id);
  }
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
  // --as: the capture on the system's skeleton, as its software would have it.
  Skeleton skeleton = capture->skeleton;
  Motion motion = std::move(*capture->motion);
  std::unique_ptr<emulators::Emulator> emulator;
  if (system != nullptr) {
    Result<CharacterFile> character = LoadCharacter(std::string(system->character), SkeletonOnly());
    if (!character) return Fail(character.message(), kExitFailure);
    Result<RetargetSetup> setup = SetUpRetarget(*args, skeleton, character->skeleton);
    if (!setup) return Fail(setup.message(), kExitFailure);
    motion = contacts::RetargetClipWithContacts(setup->retarget, setup->contacts.get(), motion);
    skeleton = character->skeleton;
    Result<std::unique_ptr<emulators::Emulator>> made = system->make(skeleton, actor);
    if (!made) return Fail(made.message(), kExitFailure);
    emulator = std::move(*made);
    options.emulator = emulator.get();
    if (!quiet) std::printf("play: onto %s: %s\n", skeleton.name().c_str(), setup->retarget.coverage.Summary().c_str());
  }
  // Before the line that says playing has begun, so whoever waits for it may stop it with SIGINT.
  const std::atomic<bool>* stop = tools::StopOnSignals();
  if (!quiet) {
    std::string to = options.server.ToString();
    for (const net::Endpoint& also : options.also_to) to += ", " + also.ToString();
    std::printf("play: %s (%zu joints, %zu frames at %.4g fps) to %s as %s\n", file.c_str(), skeleton.size(),
                motion.frame_count(), 1.0 / motion.frame_time, to.c_str(),
                system ? (std::string(system->name) + " actor '" + actor.name + "'").c_str()
                       : ("stream '" + options.stream + "'").c_str());
    std::fflush(stdout);
  }
  Result<tools::PlayReport> report = tools::Play(skeleton, motion, options, stop);
  if (!report) return Fail(report.message(), kExitFailure);
  if (!quiet) std::printf("play: %s\n", report->Format().c_str());
  return kExitOk;
}

}  // namespace animera::cli
