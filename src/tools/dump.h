// SPDX-License-Identifier: MIT
//
// `animera dump`: a recording as a listing for people, or its frames as CSV (docs/tools.md has both
// layouts). The file is streamed; a damaged record is reported and skipped by resynchronising on the
// next whole one, a cut-short tail is reported, and what could be read is still written.
//
// CSV columns: frame,joint,qx,qy,qz,qw,px,py,pz,sequence,capture_time_ns,source_send_time_ns,
// server_receive_time_ns,server_send_time_ns,arrival_ns,stream. One row per joint per frame (SourceFrame
// or TargetFrame), in the frame's rotation order; `frame` counts the frames written from 0. Joint names
// come from the newest SkeletonAnnouncement of the frame's stream (source frames) or the newest
// SubscriptionAck for it carrying target_joints (target frames) recorded before the frame; without
// one, or when the count differs, joints are named by index: "#0", "#1", ... px,py,pz is the frame's
// root_position on the row of the joint it moves (source frames: joint 0, the root; target frames:
// root_joint, none when -1) and 0,0,0 on every other row, since the wire carries no rest offsets.
// Times are nanoseconds as the frame carries them (0: absent; a SourceFrame has no server times and
// its send_time_ns is the source_send_time_ns column); arrival_ns is the recording host's
// CLOCK_MONOTONIC receive time. Floats are written with 9 significant digits, so they read back bit
// for bit.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "base/result.h"

namespace animera::tools {

struct DumpOptions {
  bool csv = false;
};

struct DumpReport {
  uint64_t records = 0;         // whole records read
  uint64_t frames = 0;          // SourceFrames and TargetFrames among them
  uint64_t not_messages = 0;    // records that are no valid message (garbage a listener received)
  uint64_t unnamed_frames = 0;  // CSV: frames written with joints named by index
  bool lost = false;            // part of the file could not be read (see problems)
  std::vector<std::string> problems;  // damage, resynchronisation and truncation messages, in file order
};

// Writes the listing (or CSV) of the recording at `path` to `out`, and each problem as it is met to
// `problems` (when not null) as "animera: MESSAGE" lines. Fails, naming the file, when it cannot be
// opened or is not a recording.
Result<DumpReport> Dump(const std::string& path, const DumpOptions& options, std::FILE* out,
                        std::FILE* problems = nullptr);

}  // namespace animera::tools
