// SPDX-License-Identifier: MIT
//
// A glTF skin as a skeleton: which skin, which nodes are its joints and in which order, and their rest
// pose from the inverse bind matrices (the bind pose).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "base/result.h"
#include "io/formats.h"
#include "io/gltf_context.h"
#include "io/gltf_nodes.h"
#include "io/gltf_vrm.h"
#include "rig/skeleton.h"

namespace animera::gltf {

// The skin named in `options`, else the only one, else a VRM's body skin (gltf_vrm.h BodySkin); an
// error listing the skins otherwise.
Result<int> ChooseSkin(const Context& c, const LoadOptions& options, const std::optional<Humanoid>& humanoid);

// One skeleton joint, and which node transforms make its local transform.
struct SkinJoint {
  int node = -1;           // -1: a root added at the origin (the joints' trees share no node)
  int parent = kNoParent;  // skeleton index
  int skin_slot = -1;      // index in skin.joints (its inverse bind matrix); -1 for an added root
  // The nodes whose local transforms, multiplied top first, give this joint's transform relative to
  // its parent joint: the nodes below the parent joint's node down to this joint's node. For the root
  // (and joints under an added origin root) it starts at the top of the node tree.
  std::vector<int> path;
  std::string name;  // the node's name, "node N" for an unnamed one, made unique ("NAME_N")
};

struct SkinSkeleton {
  std::vector<SkinJoint> joints;          // parents first, depth first in the nodes' file order
  std::vector<std::optional<Trs>> local;  // per node: its local transform, read for every node on a path
  std::vector<Joint> rest;                // per joint: name, parent, offset and rest rotation
};

// Skin `skin`'s joints, with the nodes between them folded into their paths: several roots are joined
// under their lowest common ancestor node, or a root 'root' at the origin when their trees share none.
// The rest pose is the bind pose: each joint's world transform is the inverse of its inverse bind
// matrix (the node pose for joints without one), scale folded into the offsets below it and warned
// about. Where the nodes' own pose differs from the bind pose, a warning says by how much. `parent` is
// NodeParents' result.
Result<SkinSkeleton> ReadSkin(const Context& c, int skin, const std::vector<int>& parent);

}  // namespace animera::gltf
