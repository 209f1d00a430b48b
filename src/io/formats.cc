// SPDX-License-Identifier: MIT
#include "io/formats.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "base/text_reader.h"
#include "io/builtin_characters.h"
#include "io/gltf.h"
#include "io/scene.h"
#include "io/skeleton_file.h"

namespace animera {
namespace {

std::string_view SkipBomAndSpace(std::string_view text) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  const size_t start = text.find_first_not_of(" \t\r\n");
  return start == std::string_view::npos ? std::string_view() : text.substr(start);
}

bool IsBvh(std::string_view bytes) { return SkipBomAndSpace(bytes).substr(0, 9) == "HIERARCHY"; }

Result<CharacterFile> ParseBvhCharacter(std::string_view bytes, const std::string& where, const LoadOptions& options) {
  Result<BvhFile> bvh = options.with_motion ? ParseBvh(bytes, where) : ParseBvhSkeleton(bytes, where);
  if (!bvh) return bvh.error();
  CharacterFile file;
  file.skeleton = std::move(bvh->skeleton);
  file.channels = std::move(bvh->channels);
  file.warnings = std::move(bvh->warnings);
  if (options.with_motion) file.motion = std::move(bvh->motion);
  file.clips = {""};  // BVH has one clip, without a name
  return file;
}

bool IsSkel(std::string_view bytes) {
  // The first token of the first line that is not a comment.
  std::string_view text = SkipBomAndSpace(bytes);
  while (!text.empty() && text[0] == '#') {
    const size_t end = text.find('\n');
    text = end == std::string_view::npos ? std::string_view() : SkipBomAndSpace(text.substr(end + 1));
  }
  return text.substr(0, 16) == "animera-skeleton";
}

Result<CharacterFile> ParseSkelCharacter(std::string_view bytes, const std::string& where, const LoadOptions&) {
  Result<SkeletonFile> skel = ParseSkeletonFile(bytes, where);
  if (!skel) return skel.error();
  CharacterFile file;
  file.skeleton = std::move(skel->skeleton);
  for (const EulerOrder& order : skel->channel_orders) {
    BvhJointChannels& joint = file.channels.emplace_back();
    for (int axis : order.axes) joint.channels.push_back(static_cast<Channel>(static_cast<int>(Channel::kXrotation) + axis));
  }
  return file;
}

constexpr std::string_view kBvhExtensions[] = {".bvh"};
constexpr std::string_view kSkelExtensions[] = {".skel"};
constexpr std::string_view kGltfExtensions[] = {".gltf", ".glb", ".vrm", ".vrma"};
constexpr std::string_view kSceneExtensions[] = {".fbx"};

const CharacterFormat kFormats[] = {
    {"bvh", "Biovision BVH: a skeleton and its motion", kBvhExtensions, &IsBvh, &ParseBvhCharacter},
    {"skel", "AnimeraMera .skel: a skeleton with rest rotations and axes (docs/formats.md)", kSkelExtensions, &IsSkel,
     &ParseSkelCharacter},
    {"gltf", "glTF 2.0, VRM and VRM animation: a skin's joints (a skinless VRM's humanoid), its bind pose, animations as clips", kGltfExtensions, &IsGltf,
     &ParseGltfCharacter},
    {"fbx", "FBX (through assimp): the armature's bones, takes as clips", kSceneExtensions, &IsFbx, &ParseSceneCharacter},
};

std::string Lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

std::string StemOf(std::string_view file_name) { return std::filesystem::path(std::string(file_name)).stem().string(); }

const EmbeddedFile* FindBuiltin(std::string_view name) {
  for (const EmbeddedFile& file : BuiltinCharacterFiles()) {
    if (StemOf(file.name) == name) return &file;
  }
  return nullptr;
}

}  // namespace

uint64_t LoadLimits::DefaultLoadBytes() {
  static const uint64_t bytes = [] {
    constexpr uint64_t kMiB = uint64_t{1} << 20;
    const char* text = std::getenv("ANIMERA_MAX_LOAD_MB");
    long long megabytes = 0;
    if (text == nullptr || !ParseInt(text, megabytes) || megabytes <= 0 || megabytes > (1LL << 40)) return 512 * kMiB;
    return static_cast<uint64_t>(megabytes) * kMiB;
  }();
  return bytes;
}

std::span<const CharacterFormat> CharacterFormats() { return kFormats; }

Result<CharacterFile> ParseCharacter(std::string_view bytes, const std::string& where, const LoadOptions& options) {
  const CharacterFormat* format = nullptr;
  for (const CharacterFormat& f : kFormats) {
    if (format == nullptr && f.recognise(bytes)) format = &f;
  }
  const std::string extension = Lower(std::filesystem::path(where).extension().string());
  for (const CharacterFormat& f : kFormats) {
    if (format != nullptr) break;
    if (std::find(f.extensions.begin(), f.extensions.end(), extension) != f.extensions.end()) format = &f;
  }
  if (format == nullptr) {
    std::string known;
    for (const CharacterFormat& f : kFormats) known += std::string(known.empty() ? "" : ", ") + std::string(f.name);
    return MakeError(where + ": not a character file this program reads (" + known + "); it starts with " +
                     Quoted(bytes.substr(0, std::min<size_t>(bytes.size(), 40))));
  }
  Result<CharacterFile> file = format->parse(bytes, where, options);
  if (!file) return file;
  file->path = where;
  file->format = std::string(format->name);
  return file;
}

Result<CharacterFile> LoadCharacter(const std::string& name_or_path, const LoadOptions& options) {
  if (const EmbeddedFile* builtin = IsBuiltinCharacter(name_or_path) ? FindBuiltin(name_or_path) : nullptr) {
    return ParseCharacter(builtin->contents, "built-in " + std::string(builtin->name), options);
  }
  Result<std::string> bytes = ReadFile(name_or_path);
  if (!bytes) {
    if (name_or_path.find_first_of("./") == std::string::npos) {
      std::string names;
      for (const std::string& n : BuiltinCharacterNames()) names += (names.empty() ? "" : ", ") + n;
      return MakeError(bytes.message() + " (and no built-in character has that name: " + names + ")");
    }
    return bytes.error();
  }
  return ParseCharacter(*bytes, name_or_path, options);
}

std::vector<std::string> BuiltinCharacterNames() {
  std::vector<std::string> names;
  for (const EmbeddedFile& file : BuiltinCharacterFiles()) names.push_back(StemOf(file.name));
  return names;
}

bool IsBuiltinCharacter(std::string_view name) {
  // A name with a dot or a slash is a path, so a file always wins over a built-in of the same stem.
  return name.find_first_of("./") == std::string_view::npos && FindBuiltin(name) != nullptr;
}

}  // namespace animera
