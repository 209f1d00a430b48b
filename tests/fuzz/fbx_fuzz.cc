// SPDX-License-Identifier: MIT
//
// FBX characters through the registry's FBX entry (io/scene.h): any bytes, binary or ASCII, read as
// `fuzz.fbx`: first measured against the load limit (io/fbx_budget.h), then read by assimp and turned into
// a skeleton and a clip. The limit is 64 MiB here, so a file that gets past the measure stays well inside
// libFuzzer's -rss_limit_mb; a run that passes it anyway (an allocation the measure misses) is a finding.
// The last byte's low bit picks the motion or the skeleton alone, and the reading runs under a FileGuard
// (file_guard.h): assimp opens nothing the file names.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "fuzz/file_guard.h"
#include "io/formats.h"

// assimp 5.2 leaks what it had parsed of a file it then refuses (tests/fbx_test.cc shows it with a cut
// file), and the zlib stream of a compressed array that does not inflate (it never calls inflateEnd).
// Both are allocated and lost inside libassimp, so LeakSanitizer ignores leaks from there; the second's
// stack, unwound fast, stops inside libz (built without frame pointers) at inflateInit2_, and is named
// by that. The measure's uncompress() always ends its stream.
extern "C" const char* __lsan_default_suppressions() { return "leak:libassimp.so\nleak:inflateInit2_\n"; }

namespace {

[[noreturn]] void Fail(const char* what) {
  std::fprintf(stderr, "fbx_fuzz: %s\n", what);
  std::abort();
}

const animera::CharacterFormat& Fbx() {
  for (const animera::CharacterFormat& f : animera::CharacterFormats()) {
    if (f.name == "fbx") return f;
  }
  Fail("the registry has no fbx entry");
}

volatile size_t g_sink;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace animera;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  LoadOptions options = !bytes.empty() && (bytes.back() & 1) ? SkeletonOnly() : LoadOptions{};
  options.limits.bytes = 64 << 20;
  Result<CharacterFile> file = [&] {
    const fuzz::FileGuard guard;
    return Fbx().parse(bytes, "/nonexistent/fuzz.fbx", options);
  }();
  if (!file) {
    if (file.message().rfind("/nonexistent/fuzz.fbx: ", 0) != 0) Fail("an error that does not name the file");
    g_sink = file.message().size();
    return 0;
  }
  if (!options.with_motion && file->motion) Fail("a clip read when only the skeleton was asked for");
  if (file->skeleton.empty()) Fail("a character without joints");
  if (file->motion && file->motion->joint_count != file->skeleton.size()) Fail("a clip of another joint count");
  if (file->motion && file->motion->rotations.size() != file->motion->joint_count * file->motion->frame_count()) {
    Fail("a clip whose rotations are not one per joint per frame");
  }
  g_sink = file->skeleton.size() + file->warnings.size() + file->clips.size();
  return 0;
}
