// SPDX-License-Identifier: MIT
//
// FBX characters, read with Debian's assimp (5.2): the armature's bones as a skeleton, takes as clips.
// docs/formats.md ("FBX") has the rules; in short:
//   - Joints are the nodes the meshes skin to (aiMesh::mBones) and every node between them and their
//     common ancestor, which is the root; with no skinned mesh, the animated nodes and theirs. When one
//     bone holds all the others (Blender's "Armature" object above the hips), the nodes above it are
//     folded into the root joint's rest and motion rather than made joints. assimp's "$AssimpFbx$" helper
//     nodes (pivots, pre and post rotations) are folded into the joint they belong to.
//   - The rest pose is the bind pose (the offset matrices); joints whose node pose differs are named in a
//     warning. Scale is folded into the offsets, so the skeleton is rigid and in the file's units.
//   - The skeleton keeps the file's own coordinates: its AxisConvention is what GlobalSettings says
//     (UpAxis, FrontAxis, CoordAxis and their signs; UnitScaleFactor centimetres per unit). assimp does
//     not convert them, and neither do we.
//   - Each take (aiAnimation) is a clip, sampled at the file's frame rate with slerp and lerp between keys.
#pragma once

#include <string>
#include <string_view>

#include "base/result.h"
#include "io/formats.h"

namespace animera {

// True for a binary FBX ("Kaydara FBX Binary  \0") or an ASCII one (a "; FBX" comment first, or an
// FBXHeaderExtension after nothing but comments).
bool IsFbx(std::string_view bytes);
// `where` names the file in messages; its extension is assimp's format hint (".fbx" when it has none).
Result<CharacterFile> ParseSceneCharacter(std::string_view bytes, const std::string& where, const LoadOptions& options);

}  // namespace animera
