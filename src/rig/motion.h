// SPDX-License-Identifier: MIT
//
// An animation clip on one skeleton: per frame, every joint's local rotation (in skeleton joint order)
// and the root joint's local translation. This is what a BVH file's MOTION section holds, what the
// offline retarget reads and writes, and what a live stream carries frame by frame.
#pragma once

#include <span>
#include <vector>

#include "math/quat.h"

namespace animera {

struct Motion {
  double frame_time = 1.0 / 30.0;  // seconds between frames
  size_t joint_count = 0;
  std::vector<Quat> rotations;       // frame-major: rotations[frame * joint_count + joint]
  std::vector<Vec3> root_positions;  // one per frame: the local translation of `translated_joint`
  size_t translated_joint = 0;       // the joint root motion drives: the root, unless a rig moved another

  size_t frame_count() const { return root_positions.size(); }
  std::span<const Quat> Frame(size_t frame) const {
    return std::span<const Quat>(rotations).subspan(frame * joint_count, joint_count);
  }
  std::span<Quat> Frame(size_t frame) {
    return std::span<Quat>(rotations).subspan(frame * joint_count, joint_count);
  }
};

}  // namespace animera
