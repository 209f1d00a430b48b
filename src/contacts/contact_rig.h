// SPDX-License-Identifier: MIT
//
// What the contacts pass reads, built once off the frame path from the two characters, the joint map
// and the built retarget: each leg's joints on both sides, the paths forward kinematics walks to them,
// the legs' lengths, and the thresholds in the source's units. Holds no names.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "base/result.h"
#include "math/quat.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "rig/skeleton.h"

namespace animera::contacts {

// The settings a person chooses; lengths in leg lengths of the source, speeds in leg lengths per second.
struct ContactSettings {
  double blend_seconds = 0.1;  // how long a planted foot takes to settle to its height and to let go
  // A contact point (ankle or toe) is in contact once it is lower than height_on above the floor and
  // slower than speed_on, and leaves it once it is higher than height_off or faster than speed_off.
  float height_on = 0.05f, height_off = 0.08f;
  float speed_on = 0.3f, speed_off = 0.6f;
  float soft_reach = 0.02f;  // the IK's smooth clamp starts at 98 % of a leg's full reach
};

// One leg. Paths list joints from the skeleton's root down, parents first; the named members are
// positions in them.
struct LegRig {
  std::vector<uint32_t> target_path;  // target joints: root ... upper, lower, foot [, toe]
  uint32_t upper = 0, lower = 0, foot = 0;
  int32_t toe = -1;                   // -1: the target has no toe joint on this leg
  glm::vec3 toe_offset{0.0f};         // the target toe in the foot's frame
  glm::vec3 bend_in_upper{0.0f};      // forward (where a knee bends) in the upper leg's frame at rest
  std::vector<uint32_t> source_path;  // source joints: root ... foot [, toe]
  uint32_t source_foot = 0;
  int32_t source_toe = -1;
};

struct ContactRig {
  ContactSettings settings;
  uint32_t source_joint_count = 0, target_joint_count = 0;
  std::vector<glm::vec3> source_offsets, target_offsets;  // every joint's rest offset
  int32_t target_root_joint = -1;  // the joint the retarget's root translation drives
  glm::vec3 source_up{0, 1, 0}, target_up{0, 1, 0};
  float source_leg_length = 0;   // mean of the two legs, source units
  float target_floor_scale = 1;  // target heights = this * source heights (the root scale)
  // How far to move the target's root along up so its upper legs are where the source's are, scaled:
  // the hips' height above the upper leg joints differs between characters (target units).
  float pelvis_step = 0;
  std::array<LegRig, 2> legs;    // left, right
};

// The legs' length ratio (target over source, mean of both legs): the root scale with contacts on.
Result<double> LegLengthRatio(const Skeleton& source, const Skeleton& target, const JointMap& map);

// The rig for `retarget`, built from `source`, `target` and `map` under `options`. Errors name the
// joint a leg lacks.
Result<ContactRig> BuildContactRig(const Skeleton& source, const Skeleton& target, const JointMap& map,
                                   const Retarget& retarget, const RetargetOptions& options);

}  // namespace animera::contacts
