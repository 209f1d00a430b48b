// SPDX-License-Identifier: MIT
//
// Biovision BVH: HIERARCHY (ROOT/JOINT/End Site, OFFSET, CHANNELS) and MOTION (Frames, Frame Time, one
// line of channel values per frame). Reading accepts any channel order per joint, 0 to 6 channels,
// tabs or spaces, LF or CRLF, '{' on its own line or ending a ROOT/JOINT/End Site line. Rotation
// channels are degrees; the joint's local rotation is their product in listed order (see
// math/euler.h). Position channels give the joint's local translation, replacing its OFFSET, as
// MotionBuilder and most importers read them; Motion keeps only the root's (root_positions), so
// position channels on other joints are read, dropped and warned about once. Rules: docs/formats.md.
//
// Frame count: when the file holds more complete frame lines than its "Frames:" header says (CMU's
// Boxing_Toes.bvh has one more), every line is kept and a warning says so; losing captured data would
// be worse than trusting a miscounted header. Fewer lines than the header, or a short line, is an error
// naming the line.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"
#include "rig/motion.h"
#include "math/euler.h"
#include "rig/skeleton.h"

namespace animera {

enum class Channel : uint8_t { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

struct BvhJointChannels {
  std::vector<Channel> channels;  // in file order
};

struct BvhFile {
  Skeleton skeleton;                      // BVH skeletons have identity rest rotations
  std::vector<BvhJointChannels> channels;  // per joint, skeleton order
  Motion motion;
  std::vector<std::string> warnings;      // "file:line: ..." for anything read but not trusted
};

// `where` names the text in messages (usually its path). Axes default to kBvhAxes. Joints are numbered
// in file order. Messages count frames from 0.
Result<BvhFile> ParseBvh(std::string_view text, const std::string& where);
Result<BvhFile> LoadBvh(const std::string& path);
// Reads only the HIERARCHY section, stopping at MOTION (which may be missing), for files used as a
// skeleton alone: the result has the skeleton and its channels, and no frames.
Result<BvhFile> ParseBvhSkeleton(std::string_view text, const std::string& where);

// Writes `motion` on `skeleton` as BVH. Each joint's channels come from `channels` when given (same
// joint count), else the root (and Motion::translated_joint) gets "Xposition Yposition Zposition
// Zrotation Xrotation Yrotation" and every other joint "Zrotation Xrotation Yrotation" (`channels` of
// another size is ignored; SaveBvh rejects it). Rest rotations cannot be expressed in BVH, so every
// rotation written is the joint's full local rotation; offsets are written as they are. Joints are
// written depth first, children in skeleton order, which is how a reader numbers them. Position
// channels of Motion::translated_joint carry root_positions, those of any other joint its OFFSET; with
// fewer than three rotation channels only rotations about the listed axes survive.
std::string FormatBvh(const Skeleton& skeleton, const Motion& motion,
                      const std::vector<BvhJointChannels>* channels = nullptr);
Status SaveBvh(const std::string& path, const Skeleton& skeleton, const Motion& motion,
               const std::vector<BvhJointChannels>* channels = nullptr);

}  // namespace animera
