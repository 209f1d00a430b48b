// SPDX-License-Identifier: MIT
//
// The registry of character file formats: every command, the server configuration and the tools load a
// skeleton (and, where the file has one, a motion clip) through LoadCharacter, never through a format's
// own loader. A format is picked by content first (a BVH file starts with HIERARCHY whatever its name),
// then by extension. The built-in characters (io/characters/*) are found by name wherever a file is
// expected: "humanik", "unity". To add a format, see docs/architecture.md.
#pragma once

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

// What a character file holds, in neutral terms.
struct CharacterFile {
  std::string path;    // as given, or "built-in NAME"
  std::string format;  // the registry entry that read it: "bvh", "skel"
  Skeleton skeleton;
  std::optional<Motion> motion;            // the file's clip, if it has one
  std::vector<BvhJointChannels> channels;  // how to write this skeleton back as BVH: the file's own channels
  std::vector<std::string> warnings;       // "file:line: ..." for anything read but not trusted
};

struct CharacterFormat {
  std::string_view name;                    // "bvh"
  std::string_view description;             // "Biovision BVH (hierarchy and motion)"
  std::span<const std::string_view> extensions;  // lower case, with the dot: ".bvh"
  bool (*recognise)(std::string_view bytes);      // true when the content is this format's
  // `where` names the file in messages; `with_motion` false skips a clip (a file used as a skeleton only).
  Result<CharacterFile> (*parse)(std::string_view bytes, const std::string& where, bool with_motion);
};

std::span<const CharacterFormat> CharacterFormats();

// A built-in character's name ("humanik"), or a path. Errors name the file and say what is wrong; an
// unknown extension with unrecognised content lists the formats there are.
Result<CharacterFile> LoadCharacter(const std::string& name_or_path, bool with_motion = true);
// The same from bytes already in memory; `where` is both the name in messages and what picks the format
// by extension.
Result<CharacterFile> ParseCharacter(std::string_view bytes, const std::string& where, bool with_motion = true);

// The built-in characters, by name: humanik, ipi, cmu, unity.
std::vector<std::string> BuiltinCharacterNames();
bool IsBuiltinCharacter(std::string_view name);

}  // namespace animera
