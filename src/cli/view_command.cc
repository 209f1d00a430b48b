// SPDX-License-Identifier: MIT
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "cli/args.h"
#include "cli/commands.h"
#include "cli/retarget_setup.h"
#include "cli/view_targets.h"
#include "cli/view_group.h"
#include "io/formats.h"
#include "net/udp_socket.h"
#include "server/config.h"
#include "server/server.h"
#include "tools/player.h"
#include "tools/recorded_clip.h"
#include "tools/recording.h"
#include "tools/replayer.h"
#include "viewer/viewer.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera view FILE [--targets NAMES] [--viewer [HOST:]PORT] [--seconds S] [--speed X]\n"
    "                    [--stream NAME] [--clip NAME] [--skin NAME] [--contacts]\n"
    "       animera view --listen GROUP:PORT --stream NAME --character NAME|FILE [--targets NAMES] ...\n"
    "                    (another server's multicast destination: animera view --listen G --help)\n"
    "\n"
    "Shows a recording or a capture in the web viewer, with no live source: a server on loopback ports,\n"
    "FILE played into it again and again, and each target character retargeted from it. FILE is a\n"
    "recording of sources (`animera record --listen`, .rec) or any character file (BVH, .skel, glTF/VRM,\n"
    "FBX): its clip, or its rest pose when it has none. The page's timeline plays, pauses, scrubs and\n"
    "loops a character file's clip or a recording of one stream (any other is replayed as recorded).\n"
    "Prints the viewer's address; runs until SIGINT.\n"
    "\n"
    "  --targets NAMES      comma-separated characters, files or built-in names (default: humanik)\n"
    "  --viewer [HOST:]PORT where the viewer listens (default 127.0.0.1:47880, or any free port when that\n"
    "                       is taken; port 0: any free port)\n"
    "  --seconds S          stop after this long\n"
    "  --speed X            play faster or slower\n"
    "  --stream NAME        the stream a character file is played as (default: capture)\n"
    "  --clip NAME, --skin NAME  which clip and skin of a file with several\n"
    "  --contacts           every target with contacts on (docs/contacts.md): the viewer marks planted feet\n";

bool IsRecording(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[sizeof tools::kRecordingMagic] = {};
  in.read(magic, sizeof magic);
  return in && std::equal(std::begin(magic), std::end(magic), std::begin(tools::kRecordingMagic));
}

// A skeleton without a clip is shown in its rest pose: one frame of its rest rotations.
Motion RestPoseMotion(const Skeleton& skeleton) {
  Motion m;
  m.frame_time = 1.0 / 30.0;
  m.joint_count = skeleton.size();
  for (const Joint& j : skeleton.joints()) m.rotations.push_back(j.rest_rotation);
  m.root_positions.push_back(skeleton[0].offset);
  return m;
}

}  // namespace

int RunView(const std::vector<std::string>& arguments) {
  if (ListensToAGroup(arguments)) return RunViewGroup(arguments);
  Result<Args> args = ParseArgs(arguments, {{"targets"}, {"viewer"}, {"seconds"}, {"speed"}, {"stream"}, {"clip"}, {"skin"}, {"contacts", false}, {"help", false}});
  if (!args) return Fail(args.message() + " (see animera view --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  if (args->positional.size() != 1) return Fail("view takes one FILE (see animera view --help)", kExitUsage);
  const std::string path = args->positional[0];
  Result<std::optional<double>> seconds = args->GetNumber("seconds");
  if (!seconds) return Fail(seconds.message(), kExitUsage);
  Result<std::optional<double>> speed = args->GetNumber("speed");
  if (!speed) return Fail(speed.message(), kExitUsage);
  if (speed->value_or(1) <= 0) return Fail("--speed must be above 0", kExitUsage);
  Result<net::Endpoint> viewer_address = viewer::ParseViewerAddress(args->Get("viewer").value_or(std::to_string(viewer::kDefaultViewerPort)));
  if (!viewer_address) return Fail("--viewer: " + viewer_address.message(), kExitUsage);

  // A recording of one source stream is played as a clip, as a capture is; any other is replayed as recorded.
  const bool recording_file = IsRecording(path);
  std::optional<tools::RecordedClip> recorded;
  if (recording_file) {
    if (Result<tools::RecordedClip> clip = tools::LoadRecordedClip(path)) recorded = std::move(*clip);
  }
  const bool recording = recording_file && !recorded;  // replayed as recorded
  std::optional<CharacterFile> capture;
  if (recorded) {
    capture = CharacterFile{};
    capture->skeleton = std::move(recorded->skeleton);
    capture->motion = std::move(recorded->motion);
    capture->format = "recording";
  } else if (!recording) {
    Result<CharacterFile> file = LoadClip(path, args->Get("clip").value_or(""), args->Get("skin").value_or(""));
    if (!file) return Fail(file.message(), kExitFailure);
    if (!file->motion) file->motion = RestPoseMotion(file->skeleton);
    capture = std::move(*file);
  }

  // Each target is a destination for every stream, sent to a socket of ours that nobody reads: the
  // server computes and sends its frames as for any receiver, and the viewer shows them.
  Result<ViewSetup> setup = SetUpView(args->Get("targets").value_or("humanik"), engine::kEveryStream);
  if (!setup) return Fail(setup.message(), kExitFailure);
  for (engine::Destination& d : setup->config.destinations) d.retarget.contacts = args->Has("contacts");
  Result<std::unique_ptr<server::Server>> server = StartViewServer(*setup, seconds->value_or(0));
  if (!server) return Fail(server.message(), kExitFailure);
  const server::Server* s = server->get();
  // A capture (or a recorded clip) is played by our player, which the page's timeline drives.
  PlayerControl timeline;
  viewer::ViewerOptions viewing;
  viewing.address = *viewer_address;
  if (!recording) viewing.player = &timeline;
  viewing.character_files = std::move(setup->drawn_files);
  if (capture && capture->format == "gltf") viewing.stream_files.emplace_back(args->Get("stream").value_or("capture"), path);
  Result<std::unique_ptr<viewer::Viewer>> view = viewer::Viewer::Of(*s, viewing, /*or_any_port=*/!args->Has("viewer"));
  if (!view) return Fail(view.message(), kExitFailure);

  std::atomic<bool> stop{false};
  std::string report;
  std::thread source([&] {
    if (recording) {
      tools::ReplayOptions replay;
      replay.destination = s->Bound("ingress")[0];
      replay.speed = speed->value_or(1);
      replay.loop = true;
      Result<tools::ReplayReport> r = tools::Replay(path, replay, &stop);
      report = r ? "replayed " + std::to_string(r->sent) + " datagrams in " + std::to_string(r->passes) + " passes" : "replay: " + r.message();
    } else {
      tools::PlayOptions play;
      play.server = s->Bound("ingress")[0];
      play.stream = recorded ? recorded->stream : args->Get("stream").value_or("capture");
      play.speed = speed->value_or(1);
      play.control = &timeline;
      Result<tools::PlayReport> r = tools::Play(capture->skeleton, *capture->motion, play, &stop);
      report = r ? r->Format() : "player: " + r.message();
    }
  });
  std::printf("view: %s (%s) in the viewer at %s\n", path.c_str(), recording ? "a recording, replayed" : capture->format.c_str(), (*view)->Url().c_str());
  std::fflush(stdout);
  const int code = (*server)->Run();
  stop = true;
  source.join();
  std::printf("view: %s\n", report.c_str());
  return code;
}

}  // namespace animera::cli
