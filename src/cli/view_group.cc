// SPDX-License-Identifier: MIT
#include "cli/view_group.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "cli/args.h"
#include "cli/commands.h"
#include "cli/view_targets.h"
#include "client/sender.h"
#include "client/subscriber.h"
#include "io/formats.h"
#include "net/udp_socket.h"
#include "server/config.h"
#include "server/server.h"
#include "viewer/viewer.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera view --listen GROUP:PORT --stream NAME --character NAME|FILE [--targets NAMES]\n"
    "                    [--interface IF] [--viewer [HOST:]PORT] [--seconds S]\n"
    "\n"
    "Shows what a server's multicast destination sends: joins the group (nothing is sent to it), reads\n"
    "the stream's frames and shows them as that stream in the web viewer, on the character the\n"
    "destination names (--character: a built-in name or a character file, whose joints must be the\n"
    "group's, in its order), and retargeted onto each of --targets (none by default).\n"
    "\n"
    "  --listen GROUP:PORT  the destination's group and port (e.g. 239.255.0.1:9000)\n"
    "  --interface IF       the interface to join it on (default: every interface that is up)\n";

// The character's joints are the group's, in the order its frames carry them: else the first that differs.
Status MatchesTheGroup(const Skeleton& character, const std::vector<std::string>& joints, const std::string& name) {
  for (size_t i = 0; i < std::max(character.size(), joints.size()); ++i) {
    const std::string mine = i < character.size() ? character[i].name : "(none)";
    const std::string theirs = i < joints.size() ? joints[i] : "(none)";
    if (mine != theirs) {
      return MakeError("--character " + name + ": joint " + std::to_string(i) + " is '" + mine + "', the group's frames carry '" +
                       theirs + "' there (" + std::to_string(joints.size()) + " joints)");
    }
  }
  return Ok{};
}

}  // namespace

bool ListensToAGroup(const std::vector<std::string>& arguments) {
  return std::find(arguments.begin(), arguments.end(), "--listen") != arguments.end();
}

int RunViewGroup(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"listen"}, {"stream"}, {"character"}, {"targets"}, {"interface"}, {"viewer"}, {"seconds"},
                                            {"help", false}});
  if (!args) return Fail(args.message() + " (see animera view --listen x --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  if (!args->positional.empty()) return Fail("view --listen takes no FILE", kExitUsage);
  Result<net::Endpoint> group = net::Endpoint::Parse(args->Get("listen").value_or(""));
  if (!group || !group->is_multicast()) return Fail("--listen: a multicast GROUP:PORT (e.g. 239.255.0.1:9000)", kExitUsage);
  if (!args->Has("stream") || !args->Has("character")) return Fail("view --listen needs --stream and --character", kExitUsage);
  Result<std::optional<double>> seconds = args->GetNumber("seconds");
  if (!seconds) return Fail(seconds.message(), kExitUsage);
  Result<net::Endpoint> viewer_address = viewer::ParseViewerAddress(args->Get("viewer").value_or(std::to_string(viewer::kDefaultViewerPort)));
  if (!viewer_address) return Fail("--viewer: " + viewer_address.message(), kExitUsage);
  const std::string stream = *args->Get("stream"), character_name = *args->Get("character");
  Result<CharacterFile> character = LoadCharacter(character_name, SkeletonOnly());
  if (!character) return Fail("--character: " + character.message(), kExitFailure);

  client::SubscriberOptions joining;
  joining.interface = args->Get("interface").value_or("");
  Result<client::Subscriber> subscriber = client::Subscriber::Join(*group, stream, joining);
  if (!subscriber) return Fail("view: " + subscriber.message(), kExitFailure);
  if (Status s = MatchesTheGroup(character->skeleton, subscriber->ack().target_joints, character_name); !s) return Fail(s.message(), kExitFailure);

  // A server of our own on loopback: the group's frames are its source, each target a destination
  // sent to a socket of ours nobody reads (as `view FILE` does).
  Result<ViewSetup> setup = SetUpView(args->Get("targets").value_or(""), stream);
  if (!setup) return Fail(setup.message(), kExitFailure);
  Result<std::unique_ptr<server::Server>> server = StartViewServer(*setup, seconds->value_or(0));
  if (!server) return Fail(server.message(), kExitFailure);
  viewer::ViewerOptions viewing;
  viewing.address = *viewer_address;
  viewing.character_files = std::move(setup->drawn_files);
  if (character->format == "gltf") viewing.stream_files.emplace_back(stream, character_name);
  Result<std::unique_ptr<viewer::Viewer>> view = viewer::Viewer::Of(**server, viewing, /*or_any_port=*/!args->Has("viewer"));
  if (!view) return Fail(view.message(), kExitFailure);
  Result<client::Sender> sender = client::Sender::Open((*server)->Bound("ingress")[0], stream);
  if (!sender) return Fail("view: " + sender.message(), kExitFailure);

  // Each frame the group sends, as a source frame of the stream; the skeleton announced again each second.
  std::atomic<bool> stop{false};
  std::thread relay([&] {
    client::TargetFrame frame;
    frame.rotations.reserve(character->skeleton.size());
    uint64_t last = 0;
    auto announced = std::chrono::steady_clock::time_point{};
    while (!stop.load(std::memory_order_relaxed)) {
      if (std::chrono::steady_clock::now() - announced > std::chrono::seconds(1)) {
        (void)sender->Announce(character->skeleton);
        announced = std::chrono::steady_clock::now();
      }
      if (!subscriber->WaitForFrame(last, std::chrono::milliseconds(200), frame)) {
        // A restarted source numbers its frames from 1 again: take the newest, whatever its sequence.
        if (subscriber->Latest(frame) && frame.sequence < last) last = 0;
        continue;
      }
      last = frame.sequence;
      const Vec3 root = frame.root_joint == 0 ? frame.root_position : character->skeleton[0].offset;
      (void)sender->SendFrame(frame.rotations, root, frame.capture_time_ns);
    }
  });
  std::printf("view: group %s, stream %s (%s) in the viewer at %s\n", group->ToString().c_str(), stream.c_str(), character_name.c_str(),
              (*view)->Url().c_str());
  std::fflush(stdout);
  const int code = (*server)->Run();
  stop = true;
  relay.join();
  return code;
}

}  // namespace animera::cli
