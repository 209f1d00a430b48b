// SPDX-License-Identifier: MIT
#include <cstdio>
#include <string>
#include <vector>

#include "cli/args.h"
#include "cli/commands.h"

namespace {

constexpr const char* kUsage =
    "AnimeraMera: real-time retargeting of motion capture onto game characters.\n"
    "\n"
    "usage: animera COMMAND [OPTIONS]\n"
    "\n"
    "commands:\n"
    "  serve      the live retargeting server\n"
    "  demo       the whole live path on this machine: server, player, subscriber, for ten seconds\n"
    "  play       stream a clip (BVH, glTF/VRM or FBX; --clip NAME) to a server as a live source\n"
    "  record     record datagrams as they arrive (a source's, or a subscription's) to a file\n"
    "  replay     send a recording again with its recorded timing (sources get new sessions; --exact)\n"
    "  dump       list a recording, or write its frames as CSV\n"
    "  dds-listen take the Pose samples of a DDS topic (a `destination dds`) as lines or CSV\n"
    "  view       show a recording or a capture in the web viewer, with target characters\n"
    "  retarget   retarget a whole clip (any character file) onto a target character, to CSV, BVH,\n"
    "             or glTF (.glb, .gltf, .vrm)\n"
    "  inspect    list a character's joints and clips; with two, the joint map coverage\n"
    "  bench      benchmarks: `animera bench kernel|latency|throughput`\n"
    "  keygen     write a new shared key (for networks where addresses can be forged)\n"
    "\n"
    "`animera COMMAND --help` describes a command.\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace animera::cli;
  if (argc < 2) {
    std::fputs(kUsage, stderr);
    return kExitUsage;
  }
  const std::string command = argv[1];
  const std::vector<std::string> args(argv + 2, argv + argc);
  if (command == "--help" || command == "-h" || command == "help") {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  if (command == "--version") {
    std::puts("animera " ANIMERA_VERSION);
    return kExitOk;
  }
  if (command == "serve") return RunServe(args);
  if (command == "demo") return RunDemo(args);
  if (command == "play") return RunPlay(args);
  if (command == "record") return RunRecord(args);
  if (command == "replay") return RunReplay(args);
  if (command == "dump") return RunDump(args);
  if (command == "dds-listen") return RunDdsListen(args);
  if (command == "keygen") return RunKeygen(args);
  if (command == "view") return RunView(args);
  if (command == "retarget") return RunRetarget(args);
  if (command == "inspect") return RunInspect(args);
  if (command == "bench") return RunBench(args);
  std::fprintf(stderr, "animera: error: unknown command '%s'\n\n%s", command.c_str(), kUsage);
  return kExitUsage;
}
