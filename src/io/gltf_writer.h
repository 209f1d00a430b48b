// SPDX-License-Identifier: MIT
//
// A character, and a clip on it, written as glTF 2.0: binary (.glb, .vrm) or JSON (.gltf, its buffer
// embedded as a data: URI, so the file stands alone). Two cases, docs/formats.md ("glTF output"):
//
// Skeleton only (the skeleton came from BVH, .skel or a built-in character): one node per joint, named
// after it, node i = joint i, in a scene of its own. Its translation is the joint's rest offset and its
// rotation the rest rotation, converted from the skeleton's axes and unit to glTF's (kGltfAxes) by
// AxisChange: a rotation R becomes M R M^-1 and an offset M p, a mirror included, so the world pose is the
// same pose seen in glTF's axes. A skin lists every joint with inverse bind matrices of the rest pose, so
// the file reads back as a character (an armature in Blender) though it has no mesh. End sites are not
// written.
//
// Into its own file (the skeleton came from a glTF or VRM file, `base_file`): that file is read again
// with TinyGLTF and written back with everything it holds (meshes, materials, skins, textures, images,
// cameras, other animations, extensions and extras, VRM's among them) plus one new animation. Buffer 0
// becomes the binary chunk (.glb) or a data: URI (.gltf) and the animation's data is appended to it;
// other buffers are embedded as data: URIs; images held outside the file or in data: URIs move into
// buffer 0 as buffer views, byte for byte (never decoded or re-encoded).
//
// Which node a joint drives: the one the glTF reader (src/io/gltf_skin.h) named it after. The reader
// names a joint after its node ("node N" for an unnamed node N) and makes repeated names unique as
// "NAME_N" (N the node's index). So a name that is exactly one node's name among the joints of the skin `skin`
// (every skin's, when empty) is that node; then "NAME_N" is node N when N is called NAME; then any
// other node of that name not yet taken. A joint with no node (the reader's added "root" at the origin,
// or a skeleton from elsewhere) is reported and not animated.
//
// What the node's value is. The reader's convention, which this writer relies on: the skeleton is in
// the file's own coordinates (units_per_meter says its unit; its up and forward are labels and change
// nothing here), its rest pose is the skin's bind pose (the inverse of each inverse bind matrix; the
// nodes' pose for joints without one), the root joint's rest transform is its world transform in the
// scene (whatever nodes lie above it), and a joint's local rotation is the product of the rotations of
// the nodes below its parent joint's node down to its own. So each joint's frame, posed, is its node's
// world frame (without scale), and the rotation a joint's node must take to put it where the motion
// says is
//     node rotation = C^-1 * L_a1 * ... * L_j
// where C is the fixed transform of the nodes between the node of j's nearest animated ancestor joint k
// and j's node (for no such k: the world transform of the nodes above j's node), and a1..j are the
// skeleton joints below k down to j: normally just j, so with no node between, the node's rotation is
// L_j itself, whether or not the nodes' own pose is the bind pose (castle's avatar's differs from it by
// up to 130 degrees, and the keys then differ from its nodes' rotations as much at rest). The moved
// joint's translation is
// its position in k's frame, in metres, taken through k's node scale and C^-1 into node
// coordinates. A rest pose that matches neither the nodes' pose nor the bind pose (a reader on another
// convention) is reported as a warning naming the joint.
//
// Keys: one per frame at f * frame_time seconds (a float accessor with min and max), LINEAR; a rotation
// (VEC4 float, unit, each key on the hemisphere of the one before so interpolation takes the short way)
// for every matched joint, and a translation (VEC3 float) for Motion::translated_joint. A matched node
// whose own translation is not the skeleton's offset (more than 1e-5 m apart: a file whose nodes' pose
// differs from its bind pose in lengths too) gets a one-key translation holding it at the offset. An
// animated node whose file gives a matrix gets its translation, rotation and scale instead (glTF
// animates only those).
//
// The base file's JSON is not rewritten from TinyGLTF's model, which drops empty arrays and objects,
// nulls and integers past 32 bits in extensions and extras (VRM 0.x files have such), and keeps no text
// of the top level's extensions: it is parsed with nlohmann-json and kept member for member, in the
// file's order (gltf_json.h), and only buffers, images moved into buffer 0, animated nodes given as a
// matrix, and the appended buffer views, accessors and animation change. TinyGLTF reads the file's data
// (nodes, skins, buffers, images); the JSON (gltf_json.h) and the .glb container (glb.h) are written
// here, for a new skeleton too. Which node each joint drives is planned in gltf_tracks.h.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"
#include "math/axes.h"
#include "rig/motion.h"
#include "rig/skeleton.h"

namespace animera {

// glTF's coordinates: Y up, the front faces +Z, right-handed (so the character's right is -X), metres.
inline constexpr AxisConvention kGltfAxes{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 1.0};

enum class GltfContainer {
  kBinary,  // .glb (and .vrm): JSON and one binary chunk
  kJson,    // .gltf: JSON, buffers embedded as base64 data: URIs
};
// From the file name's extension (any case): .glb and .vrm binary, .gltf JSON; nullopt for others.
std::optional<GltfContainer> GltfContainerFor(std::string_view path);

struct GltfWriteOptions {
  GltfContainer container = GltfContainer::kBinary;
  std::string animation_name = "animation";  // made unique among the file's animations (" 2", " 3", ...)
  std::string base_file;  // a glTF or VRM file to write back with the animation; empty: skeleton only
  std::string skin;       // with base_file: the skin (by name) whose joints are matched first
};

struct GltfReport {
  std::vector<std::string> warnings;  // "FILE: joint 'X': ..." for joints not written and the like
  size_t animated_nodes = 0;          // nodes the new animation drives (0 without a motion)
};

struct GltfBytes {
  std::string bytes;  // the whole file
  GltfReport report;
};

// `motion` (on `skeleton`; nullptr or no frames: no animation) written as options say. Errors name the
// base file (it cannot be read, a named skin is missing, its node tree has a cycle) or the motion (its
// joint count is not the skeleton's).
Result<GltfBytes> FormatGltf(const Skeleton& skeleton, const Motion* motion, const GltfWriteOptions& options);
// The same, written to `path` through a temporary file (base/text_reader.h WriteFile); the container
// comes from the path's extension and options.container is ignored.
Result<GltfReport> SaveGltf(const std::string& path, const Skeleton& skeleton, const Motion* motion,
                            const GltfWriteOptions& options);

}  // namespace animera
