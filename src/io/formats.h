// SPDX-License-Identifier: MIT
//
// The registry of character file formats: every command, the server configuration and the tools load a
// skeleton (and, where the file has one, a motion clip) through LoadCharacter, never through a format's
// own loader. A format is picked by content first (a BVH file starts with HIERARCHY whatever its name),
// then by extension. The built-in characters (io/builtin_characters.h) are found by name wherever a file
// is expected: "humanik", "unity". To add a format, see docs/architecture.md.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"
#include "io/bvh.h"
#include "rig/motion.h"
#include "rig/skeleton.h"

namespace animera {

// How much memory reading one file may take, checked before a parser allocates it (docs/formats.md,
// "Limits"): a file that would need more is refused with an error that names the file and the limit.
struct LoadLimits {
  uint64_t bytes = DefaultLoadBytes();

  // 512 MiB, or ANIMERA_MAX_LOAD_MB mebibytes when that is set to a positive whole number: the way a
  // user raises the limit for every command and the server alike.
  static uint64_t DefaultLoadBytes();
};

// What a caller wants from a file.
struct LoadOptions {
  bool with_motion = true;  // read the clip; false: the skeleton alone (a clip is then neither read nor checked)
  std::string clip;         // which clip, for files with several (glTF animations, FBX takes); empty: the first
  std::string skin;         // which skin, for glTF files with several; empty: the only one
  LoadLimits limits = {};
};
// The common request of everything that wants a character, not a clip.
inline LoadOptions SkeletonOnly() { return LoadOptions{false, {}, {}}; }

// What a character file holds, in neutral terms.
struct CharacterFile {
  std::string path;    // as given, or "built-in NAME"
  std::string format;  // the registry entry that read it: "bvh", "skel", "gltf", "fbx"
  Skeleton skeleton;   // its roles() are the file's own humanoid map, when it has one (VRM)
  std::optional<Motion> motion;            // the clip asked for (LoadOptions::clip), if the file has one
  std::vector<std::string> clips;          // the names of every clip the file has, in file order
  std::vector<BvhJointChannels> channels;  // how to write this skeleton back as BVH: the file's own channels
  std::vector<std::string> warnings;       // "file:line: ..." for anything read but not trusted
};

struct CharacterFormat {
  std::string_view name;                    // "bvh"
  std::string_view description;             // "Biovision BVH (hierarchy and motion)"
  std::span<const std::string_view> extensions;  // lower case, with the dot: ".bvh"
  bool (*recognise)(std::string_view bytes);      // true when the content is this format's
  // `where` names the file in messages (and, for formats whose files refer to others, e.g. a .gltf's
  // buffers, is the path they are found from).
  Result<CharacterFile> (*parse)(std::string_view bytes, const std::string& where, const LoadOptions& options);
};

std::span<const CharacterFormat> CharacterFormats();

// A built-in character's name ("humanik"), or a path. Errors name the file and say what is wrong; an
// unknown extension with unrecognised content lists the formats there are.
Result<CharacterFile> LoadCharacter(const std::string& name_or_path, const LoadOptions& options = {});
// The same from bytes already in memory; `where` is both the name in messages and what picks the format
// by extension.
Result<CharacterFile> ParseCharacter(std::string_view bytes, const std::string& where, const LoadOptions& options = {});

// The built-in characters, by name: humanik, ipi, cmu, unity, then the mocap systems' (mocopi...).
std::vector<std::string> BuiltinCharacterNames();
bool IsBuiltinCharacter(std::string_view name);

}  // namespace animera
