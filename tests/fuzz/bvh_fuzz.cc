// SPDX-License-Identifier: MIT
//
// BVH (io/bvh.h): any bytes as a .bvh file, through ParseBvh (hierarchy and motion) and
// ParseBvhSkeleton (the hierarchy alone, as characters are read). A file ParseBvh accepts is written
// again with FormatBvh, in its own channels, and must parse back to the same joints and frame count:
// the writer is checked against the reader.
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "io/bvh.h"

namespace {

[[noreturn]] void Mismatch(const char* what) {
  std::fprintf(stderr, "bvh_fuzz: %s\n", what);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace animera;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  Result<BvhFile> skeleton = ParseBvhSkeleton(text, "fuzz.bvh");
  Result<BvhFile> file = ParseBvh(text, "fuzz.bvh");
  if (!file) return 0;
  if (!skeleton) Mismatch("ParseBvh accepts a file whose hierarchy ParseBvhSkeleton refuses");
  if (skeleton->skeleton.size() != file->skeleton.size()) Mismatch("the two readers disagree on the joints");
  const std::string written = FormatBvh(file->skeleton, file->motion, &file->channels);
  Result<BvhFile> back = ParseBvh(written, "written.bvh");
  if (!back) {
    std::fprintf(stderr, "%s\n", back.message().c_str());
    Mismatch("FormatBvh wrote a file ParseBvh refuses");
  }
  if (back->skeleton.size() != file->skeleton.size()) Mismatch("a written file has other joints");
  if (back->motion.frame_count() != file->motion.frame_count()) Mismatch("a written file has another frame count");
  for (size_t j = 0; j < file->skeleton.size(); ++j) {
    if (back->skeleton[j].name != file->skeleton[j].name || back->skeleton[j].parent != file->skeleton[j].parent) {
      Mismatch("a written file names or parents a joint differently");
    }
  }
  return 0;
}
