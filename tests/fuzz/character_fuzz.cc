// SPDX-License-Identifier: MIT
//
// The character-file registry (io/formats.h): any bytes through ParseCharacter, as every command, the
// server configuration and the tools read a character. Content the registry recognises is read once,
// under a name with that format's extension; content it does not is read under each extension in
// turn (.bvh, .skel, .gltf, .glb, .vrm), which picks the format. Each is read twice: with its motion
// (a clip) and as a skeleton alone. Names are files of an empty, read-only temporary directory, so a
// glTF's relative buffer and image URIs resolve to nothing. FBX content (assimp) is left out: see
// docs/fuzzing.md.
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "io/formats.h"

namespace {

[[noreturn]] void Fail(const char* what) {
  std::fprintf(stderr, "character_fuzz: %s\n", what);
  std::abort();
}

struct EmptyDirectory {
  EmptyDirectory() {
    char name[] = "/tmp/animera_fuzz_character.XXXXXX";
    if (::mkdtemp(name) == nullptr) Fail("cannot make a temporary directory");
    path = name;
    ::chmod(name, 0500);
  }
  ~EmptyDirectory() { ::rmdir(path.c_str()); }
  std::string path;
};

constexpr std::string_view kExtensions[] = {".bvh", ".skel", ".gltf", ".glb", ".vrm"};

volatile size_t g_sink;

void Parse(std::string_view bytes, const std::string& where) {
  using namespace animera;
  for (const LoadOptions& options : {LoadOptions{}, SkeletonOnly()}) {
    Result<CharacterFile> file = ParseCharacter(bytes, where, options);
    if (!file) {
      g_sink = file.message().size();
      continue;
    }
    if (file->skeleton.empty()) Fail("a character without joints");
    if (!file->skeleton.roles().empty() && file->skeleton.roles().size() != file->skeleton.size()) {
      Fail("roles that are not one per joint");
    }
    if (file->motion && file->motion->joint_count != file->skeleton.size()) Fail("a clip of another joint count");
    if (file->motion && file->motion->rotations.size() != file->motion->joint_count * file->motion->frame_count()) {
      Fail("a clip whose rotations are not one per joint per frame");
    }
    g_sink = file->skeleton.size() + file->warnings.size() + file->clips.size();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace animera;
  static const EmptyDirectory directory;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const CharacterFormat* recognised = nullptr;
  for (const CharacterFormat& f : CharacterFormats()) {
    if (recognised == nullptr && f.recognise(bytes)) recognised = &f;
  }
  if (recognised != nullptr && recognised->name == "fbx") return -1;  // assimp: not fuzzed (docs/fuzzing.md)
  if (recognised != nullptr) {
    Parse(bytes, directory.path + "/fuzz" + std::string(recognised->extensions.front()));
    return 0;
  }
  for (std::string_view extension : kExtensions) Parse(bytes, directory.path + "/fuzz" + std::string(extension));
  return 0;
}
