// SPDX-License-Identifier: MIT
#include "cli/retarget_setup.h"

#include <algorithm>
#include <filesystem>

namespace animera::cli {

std::vector<OptionSpec> RetargetOptionSpecs() {
  return {{"map"}, {"preset"}, {"no-align", false}, {"source-axes"}, {"target-axes"}, {"root-scale"}, {"isa"}, {"contacts"}, {"contact-blend"}};
}

std::string RetargetOptionsHelp() {
  return "  --map FILE            joint map file: one `target = source` per line\n"
         "  --preset SRC:TGT      name families, e.g. cmu:humanik, ipi:unreal, cmu: (detect the target)\n"
         "                        (default: automatic, by family roles, then by normalised names)\n"
         "  --no-align            do not align the target rest pose to the source's bone directions\n"
         "  --source-axes SPEC    source axis convention: bvh|maya|unity|unreal|blender or\n"
         "                        up=y,forward=z,hand=right,unit=cm (default: the skeleton's own)\n"
         "  --target-axes SPEC    target axis convention (same forms)\n"
         "  --root-scale X        root translation factor (default: ratio of the rest hip\n"
         "                        heights; when the joint taking root motion stands low, hips with no legs,\n"
         "                        of the mapped joints' spread from it)\n"
         "  --isa NAME            kernel backend: scalar|avx2|avx512 (default: the best this CPU runs)\n"
         "  --contacts on|off     planted feet: source foot contacts, leg IK, the root scaled by the\n"
         "                        legs' length ratio (default: off; docs/contacts.md)\n"
         "  --contact-blend S     seconds a foot takes to settle and to let go (default: 0.1)\n";
}

Result<RetargetSetup> SetUpRetarget(const Args& args, const Skeleton& source, const Skeleton& target) {
  if (args.Has("map") && args.Has("preset")) return MakeError("--map and --preset cannot be used together");
  Result<JointMap> map = args.Has("map")      ? LoadJointMap(*args.Get("map"), source, target)
                         : args.Has("preset") ? PresetJointMap(*args.Get("preset"), source, target)
                                              : Result<JointMap>(AutoJointMap(source, target));
  if (!map) return map.error();

  RetargetOptions options;
  options.align_rest_pose = !args.Has("no-align");
  for (const char* side : {"source-axes", "target-axes"}) {
    if (const auto spec = args.Get(side)) {
      Result<AxisConvention> axes = ParseAxisConvention(*spec);
      if (!axes) return MakeError("--" + std::string(side) + ": " + axes.message());
      (std::string(side) == "source-axes" ? options.source_axes : options.target_axes) = *axes;
    }
  }
  Result<std::optional<double>> scale = args.GetNumber("root-scale");
  if (!scale) return scale.error();
  options.root_scale = *scale;
  if (const auto name = args.Get("isa")) {
    const std::optional<Isa> isa = ParseIsa(*name);
    if (!isa) return MakeError("--isa: unknown backend '" + *name + "' (scalar, avx2, avx512)");
    if (!IsaSupported(*isa)) return MakeError("--isa: this CPU or build cannot run '" + *name + "'");
    options.isa = *isa;
  }
  if (const auto contacts = args.Get("contacts")) {
    if (*contacts != "on" && *contacts != "off") return MakeError("--contacts: expected on or off, not '" + *contacts + "'");
    options.contacts = *contacts == "on";
  }
  Result<std::optional<double>> blend = args.GetNumber("contact-blend");
  if (!blend) return blend.error();
  if (*blend) {
    if (!(**blend >= 0) || **blend > kMaxContactBlendSeconds) {
      return MakeError("--contact-blend: seconds from 0 to " + std::to_string(static_cast<int>(kMaxContactBlendSeconds)));
    }
    options.contact_blend_seconds = **blend;
  }
  Result<contacts::ContactRetarget> built = contacts::BuildContactRetarget(source, target, *map, options);
  if (!built) return built.error();
  return RetargetSetup{std::move(*map), std::move(built->retarget), std::move(built->contacts)};
}

std::string ClipList(const std::vector<std::string>& clips) {
  if (clips.empty()) return "none";
  if (clips.size() == 1 && clips[0].empty()) return "one unnamed clip";
  std::string list;
  for (const std::string& clip : clips) list += (list.empty() ? "'" : ", '") + clip + "'";
  return list;
}

Result<CharacterFile> LoadClip(const std::string& path, const std::string& clip, const std::string& skin) {
  const auto unknown = [&](const CharacterFile& file) {
    return MakeError(file.path + ": has no clip named '" + clip + "' (clips: " + ClipList(file.clips) + ")");
  };
  const auto has = [&](const CharacterFile& file) {
    return std::find(file.clips.begin(), file.clips.end(), clip) != file.clips.end();
  };
  Result<CharacterFile> file = LoadCharacter(path, LoadOptions{true, clip, skin});
  if (file) {
    // A format with one clip (BVH) reads it whatever the name asked for.
    if (!clip.empty() && !has(*file)) return unknown(*file);
    return file;
  }
  if (clip.empty()) return file;
  // The format refused the clip: make sure the message lists the clips there are.
  Result<CharacterFile> skeleton = LoadCharacter(path, LoadOptions{false, {}, skin});
  if (skeleton && !has(*skeleton) && file.message().find("clips:") == std::string::npos) return unknown(*skeleton);
  return file;
}

std::string ClipName(const CharacterFile& file, const std::string& clip) {
  if (!clip.empty()) return clip;
  if (!file.clips.empty() && !file.clips[0].empty()) return file.clips[0];
  return std::filesystem::path(file.path).stem().string();
}

}  // namespace animera::cli
