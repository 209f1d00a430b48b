// SPDX-License-Identifier: MIT
//
// A recording of one source stream as a clip, so `view` plays it through the player and its timeline
// like a capture: the skeleton of the stream's first announcement, and each of its SourceFrames in
// the order recorded as a frame of the motion (frame k of the clip is the k-th frame recorded, bit for
// bit), with the median interval between their arrivals as the frame time.
#pragma once

#include <string>

#include "base/result.h"
#include "rig/motion.h"
#include "rig/skeleton.h"

namespace animera::tools {

struct RecordedClip {
  std::string stream;
  Skeleton skeleton;
  Motion motion;
};

// Fails, naming the file, unless the recording holds our protocol's announcements and frames of
// exactly one stream, every frame after an announcement and with its skeleton's joint count; a
// recording of anything else (VMC, several streams, a damaged stretch) is for replay as recorded.
Result<RecordedClip> LoadRecordedClip(const std::string& path);

}  // namespace animera::tools
