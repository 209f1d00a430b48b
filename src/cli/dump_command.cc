// SPDX-License-Identifier: MIT
#include <cstdio>

#include "cli/args.h"
#include "cli/commands.h"
#include "tools/dump.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera dump FILE [--csv]\n"
    "\n"
    "Lists a recording (from `animera record`): per record its index, arrival time after the first\n"
    "record, size and message (frames with stream, sequence, joint count and timestamps; acks with the\n"
    "coverage summary; OSC (VMC) bundles with their time tag and every message, e.g.\n"
    "  /VMC/Ext/Bone/Pos ,sfffffff \"Hips\" 0 0.95 0 0 0 0 1\n"
    "anything else shown as not a message). With --csv, one row per joint per frame:\n"
    "  frame,joint,qx,qy,qz,qw,px,py,pz,sequence,capture_time_ns,source_send_time_ns,\n"
    "  server_receive_time_ns,server_send_time_ns,arrival_ns,stream,pose_time_ns\n"
    "with joint names from the recorded announcement or acknowledgement, or for a VMC recording one row\n"
    "per /VMC/Ext/Bone/Pos:\n"
    "  record,frame,arrival_ns,bone,px,py,pz,qx,qy,qz,qw\n"
    "(the first frame chooses the layout; docs/tools.md).\n"
    "A damaged or cut-short recording is read as far as it can be, with a message on stderr, and the\n"
    "exit code is 1.\n"
    "\n"
    "  --csv    the frames as CSV instead of the listing\n";

}  // namespace

int RunDump(const std::vector<std::string>& arguments) {
  Result<Args> args = ParseArgs(arguments, {{"csv", false}, {"help", false}});
  if (!args) return Fail(args.message() + " (see animera dump --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  if (args->positional.size() != 1) {
    return Fail(args->positional.empty() ? "dump needs a recording (see animera dump --help)"
                                         : "unexpected argument '" + args->positional[1] + "'",
                kExitUsage);
  }
  const std::string& file = args->positional[0];
  tools::DumpOptions options;
  options.csv = args->Has("csv");
  Result<tools::DumpReport> report = tools::Dump(file, options, stdout, stderr);
  if (!report) return Fail(report.message(), kExitFailure);
  if (std::fflush(stdout) != 0 || std::ferror(stdout)) return Fail("dump: cannot write the output", kExitFailure);
  if (report->unnamed_frames > 0) {
    std::fprintf(stderr, "animera: warning: %s: %llu frames had no recorded joint names before them; their joints are "
                 "named by index (#0, #1, ...)\n", file.c_str(), static_cast<unsigned long long>(report->unnamed_frames));
  }
  if (report->other_layout > 0) {
    std::fprintf(stderr, "animera: warning: %s: %llu frames or bone messages of the other protocol were left out of the "
                 "CSV (it has the layout of its first frame)\n", file.c_str(),
                 static_cast<unsigned long long>(report->other_layout));
  }
  if (report->unreadable_bones > 0) {
    std::fprintf(stderr, "animera: warning: %s: %llu /VMC/Ext/Bone/Pos messages had no name and 7 floats; they have no "
                 "rows\n", file.c_str(), static_cast<unsigned long long>(report->unreadable_bones));
  }
  if (report->lost) {
    return Fail(file + ": part of the recording was lost; " + std::to_string(report->records) +
                " whole records were read", kExitFailure);
  }
  return kExitOk;
}

}  // namespace animera::cli
