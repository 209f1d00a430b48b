// SPDX-License-Identifier: MIT
//
// VRM in a glTF file: the humanoid bone map of VRM 0.x (extension "VRM") or 1.0 ("VRMC_vrm"), and what
// it decides for the character: which skin is the body, each joint's role, the title, the facing.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "io/gltf_context.h"
#include "math/axes.h"
#include "rig/role.h"

namespace animera::gltf {

struct HumanBone {
  std::string bone;  // VRM's name: "hips", "leftUpperArm"...
  int node = -1;
};

struct Humanoid {
  int version = 0;  // 0: VRM 0.x (extension "VRM"), 1: VRM 1.0 ("VRMC_vrm", or a .vrma's "VRMC_vrm_animation")
  std::vector<HumanBone> bones;
  std::string title;  // meta.title (0.x) or meta.name (1.0); may be empty
};

// The humanoid map of a VRM file or a VRM animation, or nothing for plain glTF. Entries that cannot be read are warned
// about and skipped: the skeleton is still usable without them. With both extensions, 1.0's is read.
std::optional<Humanoid> ReadHumanoid(const Context& c);

// For a VRM 1.0 file or a VRM animation (.vrma) without a skin: a skin of the humanoid bones' nodes,
// without inverse bind matrices, so the character is its humanoid in the nodes' pose. Nothing for a
// file with a skin, for VRM 0.x (which requires one) and for a map without bones.
std::optional<tinygltf::Skin> HumanoidSkin(const tinygltf::Model& model, const Humanoid& humanoid);

// Among the file's skins, the body's: the one holding the hips, and among several that do, the one
// holding most humanoid bones; -1 when no skin holds the hips.
int BodySkin(const tinygltf::Model& model, const Humanoid& humanoid);

// Each skeleton joint's role (Role::kCount for none), `joint_nodes[i]` being joint i's node, named in
// VRM 0.x's family (Unity's names) or 1.0's. Bones that are no joint of skin `skin`, and repeated bones
// or nodes (the first is kept), are warned about.
std::vector<Role> HumanoidRoles(const Context& c, const Humanoid& humanoid, const std::vector<int>& joint_nodes,
                                int skin);

// The axes of a glTF character: glTF's (Y up, +Z forward, right-handed, metres), except that VRM 0.x
// models face -Z.
AxisConvention CharacterAxes(const std::optional<Humanoid>& humanoid);

}  // namespace animera::gltf
