// SPDX-License-Identifier: MIT
//
// The immutable runtime table of one retarget: source skeleton -> target skeleton under one joint map
// and one set of options, laid out exactly as the frame loop reads it. Built by BuildRetarget (rig/retarget_builder.h);
// run by RetargetJob (kernel/retarget_job.h). Holds no names and no strings.
//
// Per target joint j:  target_local_j = A_j * K_j * C_j, where K_j is the source's local rotation of
// the one joint j reads (the common case, done in SIMD blocks), or the product of a chain of source
// local rotations, or identity (then A_j * C_j is the joint's constant rest rotation). docs/math.md
// derives A_j and C_j.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/mat3x3.hpp>

#include "base/aligned_allocator.h"
#include "kernel/block_view.h"
#include "kernel/isa.h"
#include "math/quat.h"

namespace animera {

// A target joint that does not read exactly one source joint: it reads the product of
// chain_sources[first, first + count) (count >= 2), or nothing (count == 0: the constant a * c).
struct ChainJoint {
  uint32_t target = 0;
  uint32_t first = 0;
  uint32_t count = 0;
  Quat a, c;
};

// Root motion: the source's hips position drives one target joint's local translation.
struct RootMotion {
  int32_t target_joint = -1;  // -1: the retarget moves no joint
  // Walk from the source root down to the source hips: position += rotation_so_far * offset, where the
  // rotation accumulates the source local rotation of each step's joint (already mirrored).
  struct Step {
    uint32_t source_joint;
    Vec3 offset;  // offset of the next joint on the path, in step joint's frame (mirrored)
  };
  std::vector<Step> path;
  glm::mat3 linear{1.0f};  // target_local_translation = linear * source_hips_position + constant
  Vec3 constant{0.0f};
  Vec3 mirror_scale{1.0f};  // per-axis sign of the handedness mirror applied to source positions
};

struct RetargetTable {
  Isa isa = Isa::kScalar;
  uint32_t lane_width = 4;
  uint32_t source_joint_count = 0;
  uint32_t target_joint_count = 0;

  // SIMD blocks covering every target joint (see kernel/block_view.h for the layout).
  uint32_t block_count = 0;
  AlignedVector<float> coefficients;
  AlignedVector<uint32_t> gather;

  // Joints the blocks compute wrongly on purpose and that are overwritten after them.
  std::vector<ChainJoint> chains;
  std::vector<uint32_t> chain_sources;

  // Handedness mirror of source rotations: x, y, z signs (see docs/math.md, "Handedness").
  bool mirror = false;
  uint32_t mirror_sign[3] = {0, 0, 0};

  RootMotion root;

  BlockView View() const {
    BlockView view;
    view.coefficients = coefficients.data();
    view.gather = gather.data();
    view.block_count = block_count;
    view.tail_lanes = block_count == 0 ? 0 : target_joint_count - (block_count - 1) * lane_width;
    view.mirror = mirror;
    for (int i = 0; i < 3; ++i) view.mirror_sign[i] = mirror_sign[i];
    return view;
  }
};

// What one target joint computes, before layout: a * (product of `sources` local rotations) * c.
// One source is the common case; none gives the constant a * c.
struct JointPlan {
  Quat a = kIdentityQuat;
  Quat c = kIdentityQuat;
  std::vector<uint32_t> sources;  // source joint indices, root side first
};

// Lays plans out as a table for `isa` (blocks padded with identity, chains after). `mirror_sign` is
// null for no handedness mirror. Root motion is left empty.
RetargetTable PackRetargetTable(Isa isa, uint32_t source_joint_count, std::span<const JointPlan> plans,
                      const uint32_t* mirror_sign = nullptr);

}  // namespace animera
