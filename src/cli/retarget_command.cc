// SPDX-License-Identifier: MIT
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>

#include "cli/commands.h"
#include "cli/retarget_setup.h"
#include "base/text_reader.h"
#include "io/csv.h"
#include "io/formats.h"
#include "io/gltf_writer.h"
#include "contacts/contact_clip.h"

namespace animera::cli {

int Fail(const std::string& message, int code) {
  std::fprintf(stderr, "animera: error: %s\n", message.c_str());
  return code;
}

namespace {

constexpr const char* kHelp =
    "usage: animera retarget --source SRC --target TGT --out OUT.csv|OUT.bvh|OUT.glb|OUT.gltf|OUT.vrm\n"
    "                        [options]\n"
    "\n"
    "Retargets every frame of a capture onto the target character with the same retarget table the live\n"
    "server uses. CSV columns: frame,joint,qx,qy,qz,qw,px,py,pz (local to the parent joint).\n"
    "BVH output writes the target skeleton and its motion. glTF output (.glb binary, .gltf JSON with the\n"
    "buffer embedded) writes one animation named after the source clip: into a copy of the target's own\n"
    "file when the target is a glTF or VRM file (its meshes, materials, skins, images and extensions\n"
    "kept; .vrm: only for a VRM target, written as VRM), otherwise a skeleton of the target's joints in glTF's axes and\n"
    "metres.\n"
    "\n"
    "options:\n"
    "  --source FILE         the capture: a character file with motion (BVH, glTF/VRM, FBX)\n"
    "  --clip NAME           which clip of a source with several (glTF animations, FBX takes);\n"
    "                        default: the first\n"
    "  --source-skin NAME    which skin of a glTF source with several\n"
    "  --target FILE|NAME    the target character: a file (BVH, .skel, glTF, VRM, FBX) or a built-in\n"
    "                        character's name\n"
    "  --skin NAME           which skin of a glTF target with several\n"
    "  --out FILE            where to write; .csv, .bvh, .glb, .gltf or .vrm\n"
    "  --quiet               no report, no progress\n";

}  // namespace

int RunRetarget(const std::vector<std::string>& arguments) {
  std::vector<OptionSpec> spec = {{"source"}, {"clip"},  {"source-skin"}, {"target"}, {"skin"},
                                  {"out"},    {"quiet", false}, {"help", false}};
  for (const OptionSpec& s : RetargetOptionSpecs()) spec.push_back(s);
  Result<Args> args = ParseArgs(arguments, spec);
  if (!args) return Fail(args.message() + " (see animera retarget --help)", kExitUsage);
  if (args->Has("help")) {
    std::printf("%s%s", kHelp, RetargetOptionsHelp().c_str());
    return kExitOk;
  }
  for (const char* required : {"source", "target", "out"}) {
    if (!args->Has(required)) return Fail(std::string("--") + required + " is required (see animera retarget --help)", kExitUsage);
  }
  if (!args->positional.empty()) return Fail("unexpected argument '" + args->positional[0] + "'", kExitUsage);
  const std::string out = *args->Get("out");
  const bool csv = out.ends_with(".csv"), bvh = out.ends_with(".bvh");
  const std::optional<GltfContainer> gltf = GltfContainerFor(out);
  if (!csv && !bvh && !gltf) return Fail("--out must name a .csv, .bvh, .glb, .gltf or .vrm file: " + out, kExitUsage);
  const bool quiet = args->Has("quiet");

  const std::string clip = args->Get("clip").value_or("");
  Result<CharacterFile> source = LoadClip(*args->Get("source"), clip, args->Get("source-skin").value_or(""));
  if (!source) return Fail(source.message(), kExitFailure);
  for (const std::string& w : source->warnings) std::fprintf(stderr, "animera: warning: %s\n", w.c_str());
  if (!source->motion) return Fail(source->path + ": has no motion to retarget (a skeleton without a clip)", kExitFailure);
  Result<CharacterFile> target = LoadCharacter(*args->Get("target"), LoadOptions{false, {}, args->Get("skin").value_or("")});
  if (!target) return Fail(target.message(), kExitFailure);
  for (const std::string& w : target->warnings) std::fprintf(stderr, "animera: warning: %s\n", w.c_str());
  // A glTF or VRM target is written back whole with the animation; anything else as a skeleton alone.
  // A .vrm is a VRM target's own file: a skeleton alone or a plain glTF has no humanoid map to carry.
  const bool into_target = gltf && target->format == "gltf" && !IsBuiltinCharacter(*args->Get("target"));
  if (gltf && out.ends_with(".vrm") && (!into_target || target->skeleton.roles().empty())) {
    return Fail("--out " + out + ": a .vrm is written into a VRM target's own file; " + target->path +
                    (into_target ? " is a glTF without a VRM humanoid map" : " is not one") + " (write .glb or .gltf)",
                kExitUsage);
  }

  Result<RetargetSetup> setup = SetUpRetarget(*args, source->skeleton, target->skeleton);
  if (!setup) return Fail(setup.message(), kExitFailure);
  const Retarget& rig = setup->retarget;
  if (!quiet) {
    std::printf("source: %s, clip '%s' (%zu joints, %zu frames at %.4g fps)\n", args->Get("source")->c_str(),
                ClipName(*source, clip).c_str(), source->skeleton.size(), source->motion->frame_count(),
                1.0 / source->motion->frame_time);
    std::printf("target: %s (%zu joints)\n", args->Get("target")->c_str(), target->skeleton.size());
    std::printf("%s", rig.coverage.Format().c_str());
    std::printf("kernel: %s (%u lanes), rest-pose alignment %s, root scale %.6g%s\n",
                std::string(IsaName(rig.table.isa)).c_str(), rig.table.lane_width,
                args->Has("no-align") ? "off" : "on", rig.root_scale,
                setup->contacts ? " (the legs' length ratio unless given), contacts on" : "");
  }

  const bool tty = !quiet && isatty(STDERR_FILENO);
  const auto started = std::chrono::steady_clock::now();
  const Motion motion = contacts::RetargetClipWithContacts(rig, setup->contacts.get(), *source->motion, [&](size_t done, size_t total) {
    if (tty) std::fprintf(stderr, "\rretargeting %zu/%zu frames (%zu%%)", done, total, total ? done * 100 / total : 100);
  });
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (tty) std::fputc('\n', stderr);

  const auto writing = std::chrono::steady_clock::now();
  std::string into;  // what the glTF output was written into, for the report
  if (csv) {
    if (Status s = WriteFile(out, FormatRetargetCsv(target->skeleton, motion)); !s) return Fail(s.message(), kExitFailure);
  } else if (gltf) {
    GltfWriteOptions options;
    options.animation_name = ClipName(*source, clip);
    if (into_target) {
      options.base_file = target->path;
      options.skin = args->Get("skin").value_or("");
      into = ", into a copy of " + target->path;
    }
    Result<GltfReport> report = SaveGltf(out, target->skeleton, &motion, options);
    if (!report) return Fail(report.message(), kExitFailure);
    for (const std::string& w : report->warnings) std::fprintf(stderr, "animera: warning: %s\n", w.c_str());
    into = ", animation '" + options.animation_name + "' on " + std::to_string(report->animated_nodes) + " nodes" + into;
  } else {
    std::vector<BvhJointChannels> channels = target->channels;
    // The joint root motion drives needs position channels to carry it.
    std::vector<Channel>& moved = channels[motion.translated_joint].channels;
    if (std::find(moved.begin(), moved.end(), Channel::kXposition) == moved.end()) {
      moved.insert(moved.begin(), {Channel::kXposition, Channel::kYposition, Channel::kZposition});
    }
    if (Status s = SaveBvh(out, target->skeleton, motion, &channels); !s) return Fail(s.message(), kExitFailure);
  }
  const double write_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - writing).count();
  if (!quiet) {
    // The time includes first-touch page faults on the output; `animera bench kernel` measures the kernel.
    std::printf("wrote %s: %zu frames x %zu joints%s (retarget took %.1f ms, writing %.1f ms)\n", out.c_str(),
                motion.frame_count(), target->skeleton.size(), into.c_str(), seconds * 1e3, write_seconds * 1e3);
  }
  return kExitOk;
}

}  // namespace animera::cli
