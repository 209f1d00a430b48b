// SPDX-License-Identifier: MIT
#include <cstdio>

#include "cli/commands.h"
#include "cli/retarget_setup.h"
#include "io/formats.h"
#include "math/euler.h"
#include "rig/name_families.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera inspect FILE [FILE2] [options]\n"
    "\n"
    "With one character (a file, or a built-in character's name): its joints, parents, offsets and rest\n"
    "rotations. With two (source, then target): both summaries and the joint map coverage the retarget\n"
    "options give. Formats: bvh, skel; built-in characters: humanik, ipi, cmu, unity.\n"
    "\n"
    "options:\n";

void PrintSkeleton(const std::string& path, const Skeleton& skeleton) {
  const FamilyMatch family = DetectFamily(skeleton);
  std::printf("%s: %zu joints, axes %s, naming %s\n", path.c_str(), skeleton.size(), ToString(skeleton.axes()).c_str(),
              family.family ? (std::string(family.family->description) + " (" + std::to_string(family.matched) +
                               " joints match)").c_str()
                            : "unknown");
  std::printf("  %3s  %-24s %-24s %-30s %-36s %s\n", "#", "joint", "parent", "offset", "rest rotation (x y z w)",
              "rest (Maya orient, deg)");
  for (size_t i = 0; i < skeleton.size(); ++i) {
    const Joint& j = skeleton[i];
    const std::array<double, 3> e = EulerFromQuat(kEulerZYX, ToGlmD(j.rest_rotation));
    char offset[64], rotation[64], orient[64];
    std::snprintf(offset, sizeof offset, "%.4f %.4f %.4f", j.offset.x, j.offset.y, j.offset.z);
    std::snprintf(rotation, sizeof rotation, "%.5f %.5f %.5f %.5f", j.rest_rotation.x, j.rest_rotation.y,
                  j.rest_rotation.z, j.rest_rotation.w);
    std::snprintf(orient, sizeof orient, "%.2f %.2f %.2f", e[2] / kDegreesToRadians, e[1] / kDegreesToRadians,
                  e[0] / kDegreesToRadians);
    std::printf("  %3zu  %-24s %-24s %-30s %-36s %s\n", i, j.name.c_str(),
                j.parent == kNoParent ? "-" : skeleton[j.parent].name.c_str(), offset, rotation, orient);
  }
}

}  // namespace

int RunInspect(const std::vector<std::string>& arguments) {
  std::vector<OptionSpec> spec = {{"help", false}};
  for (const OptionSpec& s : RetargetOptionSpecs()) spec.push_back(s);
  Result<Args> args = ParseArgs(arguments, spec);
  if (!args) return Fail(args.message() + " (see animera inspect --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s%s", kHelp, RetargetOptionsHelp().c_str());
    return kExitOk;
  }
  if (args->positional.empty() || args->positional.size() > 2) {
    return Fail("inspect takes one or two characters (see animera inspect --help)", kExitUsage);
  }
  std::vector<Skeleton> skeletons;
  for (const std::string& path : args->positional) {
    Result<CharacterFile> loaded = LoadCharacter(path, SkeletonOnly());
    if (!loaded) return Fail(loaded.message(), kExitFailure);
    for (const std::string& w : loaded->warnings) std::fprintf(stderr, "animera: warning: %s\n", w.c_str());
    PrintSkeleton(loaded->path, loaded->skeleton);
    skeletons.push_back(std::move(loaded->skeleton));
  }
  if (skeletons.size() == 2) {
    Result<RetargetSetup> setup = SetUpRetarget(*args, skeletons[0], skeletons[1]);
    if (!setup) return Fail(setup.message(), kExitFailure);
    std::printf("\ncoverage of %s -> %s\n%s", args->positional[0].c_str(), args->positional[1].c_str(),
                setup->retarget.coverage.Format().c_str());
  }
  return kExitOk;
}

}  // namespace animera::cli
