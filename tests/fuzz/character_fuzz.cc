// SPDX-License-Identifier: MIT
//
// The character-file registry (io/formats.h): any bytes through ParseCharacter, as every command, the
// server configuration and the tools read a character. Content the registry recognises is read once,
// under a name with that format's extension (.bvh, .skel, .glb for binary glTF, .gltf for JSON); content
// it does not is read under .bvh, .skel and .gltf in turn, where the extension picks the format (.glb and
// .vrm pick the same reader as .gltf). The last byte's low bit picks what is asked for: clear, the
// character with its motion; set, the skeleton alone (SkeletonOnly). Names are files of an empty,
// read-only temporary directory, and the reading runs under a FileGuard (file_guard.h): a glTF's buffer
// and image URIs, wherever they point, open nothing, and an attempt to write aborts. FBX content
// (assimp) has a target of its own, fbx_fuzz.cc.
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "fuzz/file_guard.h"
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

constexpr std::string_view kExtensions[] = {".bvh", ".skel", ".gltf"};

volatile size_t g_sink;

void Parse(std::string_view bytes, const std::string& where) {
  using namespace animera;
  const LoadOptions options = !bytes.empty() && (bytes.back() & 1) ? SkeletonOnly() : LoadOptions{};
  {
    Result<CharacterFile> file = [&] {
      const fuzz::FileGuard guard;
      return ParseCharacter(bytes, where, options);
    }();
    if (!file) {
      g_sink = file.message().size();
      return;
    }
    if (!options.with_motion && file->motion) Fail("a clip read when only the skeleton was asked for");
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
  if (recognised != nullptr && recognised->name == "fbx") return -1;  // fbx_fuzz.cc is its target
  if (recognised != nullptr) {
    const std::string_view extension = recognised->name != "gltf" ? recognised->extensions.front()
                                       : bytes.substr(0, 4) == "glTF"  ? ".glb"
                                                                       : ".gltf";
    Parse(bytes, directory.path + "/fuzz" + std::string(extension));
    return 0;
  }
  for (std::string_view extension : kExtensions) Parse(bytes, directory.path + "/fuzz" + std::string(extension));
  return 0;
}
