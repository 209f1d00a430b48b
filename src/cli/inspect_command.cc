// SPDX-License-Identifier: MIT
#include <cstdio>
#include <optional>
#include <string>

#include "base/text_reader.h"
#include "cli/commands.h"
#include "cli/retarget_setup.h"
#include "io/bvh.h"
#include "io/formats.h"
#include "io/gltf_writer.h"
#include "io/skeleton_file.h"
#include "math/euler.h"
#include "rig/name_families.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera inspect FILE [FILE2] [--out OUT.skel|OUT.bvh|OUT.glb|OUT.gltf] [--skin NAME] [options]\n"
    "\n"
    "With one character (a file, or a built-in character's name): its joints, parents, offsets and rest\n"
    "rotations, and the clips the file holds. With two (source, then target): both summaries and the\n"
    "joint map coverage the retarget options give. Formats: bvh, skel, gltf (and VRM), fbx; built-in\n"
    "characters: humanik, ipi, cmu, unity.\n"
    "\n"
    "options:\n"
    "  --out FILE            write the (first) character's skeleton: .skel (rest rotations and axes),\n"
    "                        .bvh (its rest pose as one frame: BVH has no rest rotations), or .glb/.gltf\n"
    "                        (a skin of its joints in glTF's axes and metres, no mesh)\n"
    "  --skin NAME           which skin of a glTF file with several\n";

// The files --out writes (a .vrm would need a VRM's humanoid map, which a skeleton alone has not).
bool Writable(const std::string& out) {
  return out.ends_with(".skel") || out.ends_with(".bvh") || out.ends_with(".glb") || out.ends_with(".gltf");
}

// Writes the character's skeleton to `out` (Writable), in the format its extension names.
int WriteCharacter(const CharacterFile& file, const std::string& out) {
  const Skeleton& skeleton = file.skeleton;
  if (out.ends_with(".skel")) {
    // A .skel line is whitespace-separated tokens, '#' starting a comment.
    for (const Joint& j : skeleton.joints()) {
      if (j.name.find_first_of(" \t#") != std::string::npos) {
        return Fail(out + ": joint '" + j.name + "': a .skel joint name cannot hold spaces or '#'; write .bvh or .glb", kExitFailure);
      }
    }
    if (Status s = WriteFile(out, FormatSkeletonFile(skeleton)); !s) return Fail(s.message(), kExitFailure);
  } else if (out.ends_with(".bvh")) {
    Motion rest;
    rest.joint_count = skeleton.size();
    for (const Joint& j : skeleton.joints()) rest.rotations.push_back(j.rest_rotation);
    rest.root_positions.push_back(skeleton[0].offset);
    const bool own = file.channels.size() == skeleton.size();
    if (Status s = SaveBvh(out, skeleton, rest, own ? &file.channels : nullptr); !s) return Fail(s.message(), kExitFailure);
  } else {
    Result<GltfReport> report = SaveGltf(out, skeleton, nullptr, GltfWriteOptions{});
    if (!report) return Fail(report.message(), kExitFailure);
    for (const std::string& w : report->warnings) std::fprintf(stderr, "animera: warning: %s\n", w.c_str());
  }
  std::printf("wrote %s: %zu joints\n", out.c_str(), skeleton.size());
  return kExitOk;
}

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
  std::vector<OptionSpec> spec = {{"out"}, {"skin"}, {"help", false}};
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
  const std::optional<std::string> out = args->Get("out");
  if (out && !Writable(*out)) {
    return Fail("--out must name a .skel, .bvh, .glb or .gltf file: " + *out, kExitUsage);
  }
  std::vector<Skeleton> skeletons;
  for (const std::string& path : args->positional) {
    Result<CharacterFile> loaded = LoadCharacter(path, LoadOptions{false, {}, args->Get("skin").value_or("")});
    if (!loaded) return Fail(loaded.message(), kExitFailure);
    for (const std::string& w : loaded->warnings) std::fprintf(stderr, "animera: warning: %s\n", w.c_str());
    PrintSkeleton(loaded->path, loaded->skeleton);
    std::printf("  clips: %s\n", ClipList(loaded->clips).c_str());
    if (out && skeletons.empty()) {
      if (const int code = WriteCharacter(*loaded, *out); code != kExitOk) return code;
    }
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
