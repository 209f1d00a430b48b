// SPDX-License-Identifier: MIT
//
// What the viewer shows, without sockets or threads: skeleton poses carried into one display frame
// (three.js's: Y up, facing +Z, right-handed, metres), the fidelity of each mapped target bone, and
// the JSON messages the page reads (docs/viewer.md lists their fields).
//
// Fidelity. A mapped target joint t starts a bone when exactly one mapped joint c has t as its nearest
// mapped ancestor: the bone is the segment t -> c, the one t's rotation turns. Its source counterpart
// is the segment between the source joints t and c map to. The angle between the two world
// directions, both in the display frame, is t's fidelity: near 0 when the target's limb points where
// the actor's does; a wrong rest pose shows as tens of degrees (a map swapping whole limbs does not:
// both bones then point alike). Ends, branches (hips, chest: no one bone), unmapped joints and
// zero-length segments have none.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "engine/pose_board.h"
#include "math/axes.h"
#include "protocols/control.h"
#include "rig/retarget_builder.h"
#include "rig/skeleton.h"

namespace animera::viewer {

inline constexpr AxisConvention kDisplayAxes{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 1.0};

// World transforms of one pose in the display frame.
struct WorldPose {
  std::vector<glm::vec3> positions;  // metres
  std::vector<glm::quat> rotations;  // the joint's world rotation, conjugated into the display frame
};

// Forward kinematics of `local` (the skeleton's joint order, local to parents, in `axes`), with
// `root_position` as the local translation of `root_joint` (-1: every joint keeps its offset).
void ComputeWorldPose(const Skeleton& skeleton, const AxisConvention& axes, std::span<const Quat> local, int root_joint,
                      Vec3 root_position, WorldPose& out);

// The display-frame directions of a skeleton's own x, y and z axes (a mirror when its frame is
// left-handed): a joint's axes on screen are its display rotation applied to these.
std::array<glm::vec3, 3> DisplayBasis(const AxisConvention& axes);

struct MappedBone {
  int target_joint = -1, target_child = -1;  // the bone t -> c
  int source_joint = -1, source_child = -1;  // source(t) -> source(c)
};
// The bones whose fidelity is measured (see above), from a coverage report's mapped pairs.
std::vector<MappedBone> MappedBones(const Skeleton& source, const Skeleton& target, const Coverage& coverage);
// Per target joint, the angle in degrees between the target bone it starts and its source bone;
// nullopt where the joint starts no measured bone.
std::vector<std::optional<float>> BoneAngles(const WorldPose& source, const WorldPose& target, std::span<const MappedBone> bones,
                                             size_t target_joints);

// The messages, one JSON object each.
// `models`: the characters with a file the page may draw (ViewerOptions::character_files), and
// `stream_models` the streams (ViewerOptions::stream_files); each target or stream of one carries
// `model`, the file's address on the viewer.
std::string SceneMessage(const engine::ObservedScene& scene, std::span<const std::pair<std::string, std::string>> models = {},
                         std::span<const std::pair<std::string, std::string>> stream_models = {});
struct FootMarker;  // contact_markers.h
struct PoseView {
  std::string_view key;  // a stream's name, or an output's id as text
  uint64_t writes = 0;   // poses written to the track so far
  const WorldPose* pose = nullptr;
  const std::vector<std::optional<float>>* fidelity = nullptr;  // outputs only
  const std::array<FootMarker, 2>* feet = nullptr;  // outputs with contacts on only (contact_markers.h)
};
// `player`: the frame message's `player` field, JSON (viewer/player_commands.h's PlayerJson).
std::string FrameMessage(uint64_t tick, std::span<const PoseView> streams, std::span<const PoseView> targets,
                         std::string_view player = "null");
// `rates` from the snapshot before, `seconds` apart (0: none yet).
std::string StatsMessage(const StatsInfo& now, const StatsInfo& before, double seconds);

// A JSON string literal, quotes included.
std::string JsonString(std::string_view text);

}  // namespace animera::viewer
