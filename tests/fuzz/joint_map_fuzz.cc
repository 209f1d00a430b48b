// SPDX-License-Identifier: MIT
//
// Joint map files (rig/joint_map.h): any bytes through ParseJointMap from the built-in cmu onto the
// built-in humanik (and back the other way). A map it accepts is written again with FormatJointMap and
// must parse back to the same map, and is then built into a retarget (rig/retarget_builder.h), as an
// output with a `map` is.
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "fuzz/fixtures.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"

namespace {

[[noreturn]] void Mismatch(const char* what) {
  std::fprintf(stderr, "joint_map_fuzz: %s\n", what);
  std::abort();
}

void Check(std::string_view text, const animera::Skeleton& source, const animera::Skeleton& target) {
  using namespace animera;
  Result<JointMap> map = ParseJointMap(text, "fuzz.map", source, target);
  if (!map) return;
  if (map->source_of_target.size() != target.size()) Mismatch("a map with another target joint count");
  for (int s : map->source_of_target) {
    if (s < -1 || s >= static_cast<int>(source.size())) Mismatch("a map to a source joint that does not exist");
  }
  const std::string written = FormatJointMap(*map, source, target);
  Result<JointMap> back = ParseJointMap(written, "written.map", source, target);
  if (!back) {
    std::fprintf(stderr, "%s\n", back.message().c_str());
    Mismatch("FormatJointMap wrote a map ParseJointMap refuses");
  }
  if (back->source_of_target != map->source_of_target) Mismatch("a written map reads back as another map");
  for (bool align : {true, false}) {
    RetargetOptions options;
    options.align_rest_pose = align;
    (void)BuildRetarget(source, target, *map, options);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace animera;
  static const Skeleton& cmu = fuzz::Builtin("cmu");
  static const Skeleton& humanik = fuzz::Builtin("humanik");
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  Check(text, cmu, humanik);
  Check(text, humanik, cmu);
  return 0;
}
