// SPDX-License-Identifier: MIT
//
// The .skel skeleton description (io/skeleton_file.h): any bytes through ParseSkeletonFile. A file it
// accepts is written again with FormatSkeletonFile and must parse back to the same joints: the writer
// is checked against the reader.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "io/skeleton_file.h"

namespace {

[[noreturn]] void Mismatch(const char* what) {
  std::fprintf(stderr, "skel_fuzz: %s\n", what);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace animera;
  Result<SkeletonFile> file = ParseSkeletonFile(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.skel");
  if (!file) return 0;
  const std::string written = FormatSkeletonFile(file->skeleton);
  Result<SkeletonFile> back = ParseSkeletonFile(written, "written.skel");
  if (!back) {
    std::fprintf(stderr, "%s\n", back.message().c_str());
    Mismatch("FormatSkeletonFile wrote a file ParseSkeletonFile refuses");
  }
  if (back->skeleton.size() != file->skeleton.size()) Mismatch("a written file has other joints");
  const AxisConvention &a = back->skeleton.axes(), &b = file->skeleton.axes();
  // Units are written with six significant digits (FormatAxes' "%g"): equal to within that.
  if (a.up != b.up || a.forward != b.forward || a.handedness != b.handedness ||
      std::abs(a.units_per_meter - b.units_per_meter) > 1e-5 * std::abs(b.units_per_meter)) {
    Mismatch("a written file has another axis convention");
  }
  for (size_t j = 0; j < file->skeleton.size(); ++j) {
    if (back->skeleton[j].name != file->skeleton[j].name || back->skeleton[j].parent != file->skeleton[j].parent) {
      Mismatch("a written file names or parents a joint differently");
    }
  }
  return 0;
}
