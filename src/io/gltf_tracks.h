// SPDX-License-Identifier: MIT
//
// The glTF writer's plan of tracks: which node each joint drives in the file written into, and the fixed
// transforms its keys pass through (gltf_writer.h, "Which node a joint drives" and "What the node's
// value is").
#pragma once

#include <string>
#include <vector>

#include <tiny_gltf.h>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat4x4.hpp>

#include "base/result.h"
#include "io/gltf_writer.h"
#include "math/axes.h"
#include "rig/skeleton.h"

namespace animera::gltf {

// One animated node: the joints whose local rotations compose into its rotation, and the fixed nodes
// between it and the node of the nearest animated ancestor joint (gltf_writer.h).
struct Track {
  int joint = 0;
  int node = 0;
  std::vector<int> path;              // skeleton joints, the one nearest that ancestor first; ends with `joint`
  glm::dmat4 fixed_inverse{1.0};      // C^-1
  glm::dquat fixed_inverse_rotation{1.0, 0.0, 0.0, 0.0};
  bool copy = true;                   // the key is the joint's own local rotation (path {joint}, C identity)
};

struct Plan {
  std::vector<Track> tracks;
  int moved = -1;                     // the track whose node takes Motion::root_positions, or -1
  AxisChange change;                  // skeleton coordinates to the file's
  // The change leaves rotations as they are (the same axes, perhaps another unit): keys are copied.
  bool RotationsUnchanged() const {
    return change.identity || (change.determinant == 1.0f && change.orthogonal == glm::mat3(1.0f));
  }
};

// A node's local transform, from its matrix or its translation, rotation and scale.
glm::dmat4 LocalMatrix(const tinygltf::Node& node);
// The rotation of a transform that may carry scale (and a mirror, folded out of the first axis).
glm::dquat RotationOf(const glm::dmat4& m);

// Matches the skeleton's joints to the nodes of `model` (the file options.base_file, read) and plans
// each matched joint's track; joints with no node, or whose node lies below a joint that is not their
// ancestor, are warned about and not animated, and so is a rest pose that matches neither the nodes'
// pose nor the bind pose. Errors: a skin options.skin names that the file lacks, a node tree that is no
// forest.
Result<Plan> PlanFileTracks(const Skeleton& skeleton, const tinygltf::Model& model, const GltfWriteOptions& options,
                            std::vector<std::string>& warnings);

}  // namespace animera::gltf
