// SPDX-License-Identifier: MIT
//
// `animera dump`: a recording as a listing for people, or its frames as CSV (docs/tools.md has both
// layouts). The file is streamed; a damaged record is reported and skipped by resynchronising on the
// next whole one, a cut-short tail is reported, and what could be read is still written.
//
// Records are read as what they are: a verified FlatBuffers message (native::Inspect) is described as
// its kind; a record that starts like OSC ('/' or "#bundle\0": never a FlatBuffers root offset, which is
// a multiple of 4) is validated (osc::Validate) and listed message by message, bundles with their time
// tag and nested bundles indented, each message as address, type tags and arguments:
//   /VMC/Ext/Bone/Pos ,sfffffff "Hips" 0 0.95 0 0 0 0 1
// (floats in the fewest digits that read back to the same float, strings quoted), a bundle's line ending
// in a VMC summary ("VMC: root, 18 bones" ... "VMC: 14 bones, OK 1, T 0.35, Apply"); anything else, and
// OSC that fails validation, is "not a message:" with the reason.
//
// CSV columns: frame,joint,qx,qy,qz,qw,px,py,pz,sequence,capture_time_ns,source_send_time_ns,
// server_receive_time_ns,server_send_time_ns,arrival_ns,stream,pose_time_ns. One row per joint per frame (SourceFrame
// or TargetFrame), in the frame's rotation order; `frame` counts the frames written from 0. Joint names
// come from the newest SkeletonAnnouncement of the frame's stream (source frames) or the newest
// SubscriptionAck carrying target_joints or OutputDescription (a multicast group's) for it (target
// frames) recorded before the frame; without one, or when the count differs, joints are named by
// index: "#0", "#1", ... px,py,pz is the frame's root_position on the row of the joint it moves (source
// frames: joint 0, the root; target frames: root_joint, none when -1) and 0,0,0 on every other row,
// since the wire carries no rest offsets.
// Times are nanoseconds as the frame carries them (0: absent; a SourceFrame has no server times and
// its send_time_ns is the source_send_time_ns column; pose_time_ns, a TargetFrame's instant of the
// source timeline, is 0 for source frames); arrival_ns is the recording host's
// CLOCK_MONOTONIC receive time. Floats are written with 9 significant digits, so they read back bit
// for bit.
//
// VMC CSV columns: record,frame,arrival_ns,bone,px,py,pz,qx,qy,qz,qw. One row per /VMC/Ext/Bone/Pos
// message (a name and 7 floats; further arguments ignored), in file order: `record` is the record's
// index, `frame` counts the /VMC/Ext/Blend/Apply messages before the row in the file (so the bones of
// one frame and the Apply that ends it share it; a sender without Apply leaves every row at 0), px..qw
// the message's floats as sent (Unity space, local to the parent bone). /VMC/Ext/Root/Pos and the other
// VMC messages have no rows. One CSV holds one layout: the first frame written (a native SourceFrame or
// TargetFrame, or a Bone/Pos) chooses it, and frames of the other protocol are counted, not written.
// A recording with neither gets the native header alone.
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
  uint64_t osc = 0;             // valid OSC datagrams among them
  uint64_t vmc_frames = 0;      // /VMC/Ext/Blend/Apply messages in those (each ends a VMC frame)
  uint64_t not_messages = 0;    // records that are no valid message (garbage a listener received)
  uint64_t unnamed_frames = 0;  // CSV: frames written with joints named by index
  uint64_t vmc_rows = 0;        // CSV: rows written for /VMC/Ext/Bone/Pos messages
  uint64_t unreadable_bones = 0;  // CSV: /VMC/Ext/Bone/Pos messages without a name and 7 floats: no row
  uint64_t other_layout = 0;    // CSV: frames (native) or Bone/Pos messages (VMC) not written, the
                                // CSV having the other protocol's layout
  bool lost = false;            // part of the file could not be read (see problems)
  std::vector<std::string> problems;  // damage, resynchronisation and truncation messages, in file order
};

// Writes the listing (or CSV) of the recording at `path` to `out`, and each problem as it is met to
// `problems` (when not null) as "animera: MESSAGE" lines. Fails, naming the file, when it cannot be
// opened or is not a recording.
Result<DumpReport> Dump(const std::string& path, const DumpOptions& options, std::FILE* out,
                        std::FILE* problems = nullptr);

}  // namespace animera::tools
