// SPDX-License-Identifier: MIT
//
// A glTF character is one skin's joints in their bind pose, with the file's animations sampled into
// clips. docs/formats.md ("glTF 2.0 and VRM") states the rules; this file reads a document into a
// Skeleton and a Motion, with its parts in rooms of their own: accessors (gltf_accessors.h), nodes
// (gltf_nodes.h), VRM's humanoid map (gltf_vrm.h), the skin and its rest pose (gltf_skin.h), and key
// sampling (key_sampling.h). TinyGLTF parses the JSON and the buffers; everything read out of its
// model is checked, because TinyGLTF checks little of it.
#include "io/gltf.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <utility>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>

#include "io/glb.h"
#include "io/gltf_accessors.h"
#include "io/gltf_context.h"
#include "io/gltf_nodes.h"
#include "io/gltf_skin.h"
#include "io/gltf_vrm.h"
#include "io/json_depth.h"
#include "io/key_sampling.h"

namespace animera {
namespace {

using glm::dmat3;
using glm::dmat4;
using glm::dquat;
using glm::dvec3;
using namespace gltf;  // the reader's own parts

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) lines.push_back(std::move(line));
    start = end + 1;
  }
  return lines;
}

// ---------------------------------------------------------------------------------------------------
// Loading: TinyGLTF with an image loader that keeps images as they are.

// Images are neither decoded nor copied: a character needs none, and TinyGLTF hands this callback a
// pointer into a buffer view whose length it has not checked against the buffer, so reading it could
// run past the end of a broken file's buffer. The images' bytes stay untouched where they are.
bool KeepImageAsIs(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
                   void*) {
  return true;
}

// The JSON is measured before TinyGLTF parses it: its nesting, which TinyGLTF follows by recursion, and
// what its tree of the JSON will take (json_depth.h).
Status CheckJson(std::string_view json, const LoadLimits& limits, const std::string& where) {
  const JsonShape shape = MeasureJson(json);
  if (shape.depth > kMaxJsonDepth) {
    return MakeError(Cat(where, ": its JSON nests arrays and objects more than ", Str(kMaxJsonDepth),
                         " deep; a glTF file is read to at most that depth"));
  }
  if (const size_t tree = shape.TreeBytes(json.size()); tree > limits.bytes) {
    return MakeError(Cat(where, ": its JSON of ", Str(json.size()), " bytes holds ", Str(shape.values),
                         " values, whose tree would take ", Str(tree >> 20), " MiB, more than the load limit of ",
                         Str(static_cast<size_t>(limits.bytes >> 20)), " MiB (ANIMERA_MAX_LOAD_MB raises it; docs/formats.md)"));
  }
  return Ok{};
}

Result<tinygltf::Model> LoadModel(std::string_view bytes, const std::string& where, const LoadLimits& limits,
                                  std::vector<std::string>& warnings) {
  if (bytes.size() > std::numeric_limits<unsigned int>::max()) {
    return MakeError(Cat(where, ": is ", Str(bytes.size()), " bytes; glTF files over 4 GiB are not read"));
  }
  // TinyGLTF 2.7 checks a BIN chunk's length without the chunk's own 8-byte header, so a chunk that
  // claims those bytes would have it read past the end of the file: the container is checked first.
  std::string_view json = bytes;
  if (IsGlb(bytes)) {
    Result<GlbChunks> chunks = ReadGlb(bytes, where);
    if (!chunks) return chunks.error();
    json = chunks->json;
  }
  if (Status s = CheckJson(json, limits, where); !s) return s.error();
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&KeepImageAsIs, nullptr);
  tinygltf::Model model;
  std::string error, warning;
  const std::string base_dir = std::filesystem::path(where).parent_path().string();
  const auto length = static_cast<unsigned int>(bytes.size());
  bool ok = false;
  try {
    ok = IsGlb(bytes)
             ? loader.LoadBinaryFromMemory(&model, &error, &warning,
                                           reinterpret_cast<const unsigned char*>(bytes.data()), length, base_dir)
             : loader.LoadASCIIFromString(&model, &error, &warning, bytes.data(), length, base_dir);
  } catch (const std::exception& e) {
    return MakeError(Cat(where, ": TinyGLTF failed reading it: ", e.what()));
  }
  for (const std::string& line : Lines(warning)) warnings.push_back(Cat(where, ": TinyGLTF: ", line));
  if (!ok) {
    std::string message;
    for (const std::string& line : Lines(error)) message += Cat(message.empty() ? "" : "; ", line);
    if (message.find("File not found") != std::string::npos) {
      message += Cat(" (a .gltf's buffers are found relative to its own directory, '",
                     base_dir.empty() ? "." : base_dir, "')");
    }
    return MakeError(Cat(where, ": TinyGLTF cannot read it: ", message.empty() ? "no reason given" : message));
  }
  return model;
}

// ---------------------------------------------------------------------------------------------------
// Clips.

Result<KeyTrack> ReadSampler(const Context& c, const tinygltf::Animation& animation, const std::string& clip, int index,
                            int width, const std::string& target) {
  const tinygltf::AnimationSampler& gs = animation.samplers[index];
  const std::string what = Cat("clip ", QuotedName(clip), " sampler ", Str(index), " (", target, ")");
  KeyTrack s;
  s.width = width;
  if (gs.interpolation == "LINEAR" || gs.interpolation.empty()) {
    s.interpolation = KeyInterpolation::kLinear;
  } else if (gs.interpolation == "STEP") {
    s.interpolation = KeyInterpolation::kStep;
  } else if (gs.interpolation == "CUBICSPLINE") {
    s.interpolation = KeyInterpolation::kCubic;
  } else {
    return c.Fail(Cat(what, ": unknown interpolation '", gs.interpolation, "' (LINEAR, STEP or CUBICSPLINE)"));
  }
  Result<std::vector<double>> times = ReadAccessor(c, gs.input, TINYGLTF_TYPE_SCALAR, false, Cat(what, " input"));
  if (!times) return times.error();
  if (times->empty()) return c.Fail(Cat(what, ": input accessor ", Str(gs.input), " has no keys"));
  for (size_t k = 1; k < times->size(); ++k) {
    if ((*times)[k] < (*times)[k - 1]) {
      return c.Fail(Cat(what, ": input accessor ", Str(gs.input), ": key ", Str(k), " time ", Num((*times)[k], 7),
                        " comes before key ", Str(k - 1), "'s ", Num((*times)[k - 1], 7), "; key times must increase"));
    }
  }
  Result<std::vector<double>> values = ReadAccessor(c, gs.output, width == 4 ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3,
                                                    width == 4, Cat(what, " output"));
  if (!values) return values.error();
  const size_t per_key = s.interpolation == KeyInterpolation::kCubic ? 3 : 1;
  const size_t keys = values->size() / static_cast<size_t>(width);
  if (keys != times->size() * per_key) {
    return c.Fail(Cat(what, ": output accessor ", Str(gs.output), " has ", Str(keys), " values for ",
                      Str(times->size()), " key times",
                      per_key == 3 ? " (CUBICSPLINE needs 3 per key)" : " (it needs one per key)"));
  }
  s.times = std::move(*times);
  s.values = std::move(*values);
  for (size_t k = 0; width == 4 && k < s.times.size(); ++k) {
    if (!(glm::length(s.Rotation(s.ValueElement(k))) > 1e-6)) {
      return c.Fail(Cat(what, ": output accessor ", Str(gs.output), ": rotation key ", Str(k),
                        " is zero, not a unit quaternion"));
    }
  }
  return s;
}

// The frame rate the keys suggest: the median interval between keys, as a rate, rounded to a whole
// number of frames per second when within 1% of one; 30 when there is none or it lies outside 15..1000 Hz.
double FrameRate(const std::vector<const KeyTrack*>& samplers) {
  std::vector<double> intervals;
  std::set<const std::vector<double>*> seen;
  for (const KeyTrack* s : samplers) {
    if (!seen.insert(&s->times).second) continue;
    for (size_t k = 1; k < s->times.size(); ++k) {
      const double d = s->times[k] - s->times[k - 1];
      if (d > 1e-9) intervals.push_back(d);
    }
  }
  if (intervals.empty()) return 30.0;
  std::nth_element(intervals.begin(), intervals.begin() + static_cast<long>(intervals.size() / 2), intervals.end());
  double rate = 1.0 / intervals[intervals.size() / 2];
  if (std::abs(rate - std::round(rate)) < 0.01 * rate) rate = std::round(rate);
  return rate >= 15.0 && rate <= 1000.0 ? rate : 30.0;
}

// ---------------------------------------------------------------------------------------------------
// The whole read.

constexpr size_t kMaxFrames = 2'000'000;
constexpr size_t kMaxFrameValues = 50'000'000;  // frames times joints: 800 MB of rotations

class GltfReader {
 public:
  GltfReader(const tinygltf::Model& model, const std::string& where, std::vector<std::string>& warnings)
      : c_{model, where, warnings} {}

  Result<CharacterFile> Read(const LoadOptions& options);

 private:
  Result<Motion> SampleClip(int animation, const std::string& name);

  Context c_;
  SkinSkeleton skin_;
};

// A frame is what the file plays at that time: every node on a joint's path takes its animated
// translation and rotation where a channel targets it and its own (node) transform otherwise. The
// joint's local rotation is the product of its path's rotations (the animated node rotation itself
// when the parent joint's node is its parent node); the root's translation is its node's world
// position. The rest pose stays the bind pose, so a joint no channel moves shows its node pose, as in
// any glTF player, even where that differs from its rest.
Result<Motion> GltfReader::SampleClip(int index, const std::string& name) {
  const tinygltf::Animation& animation = c_.model.animations[index];
  const size_t node_count = c_.model.nodes.size();
  std::vector<char> on_path(node_count, 0);
  for (const SkinJoint& j : skin_.joints) {
    for (const int node : j.path) on_path[node] = 1;
  }
  std::map<int, KeyTrack> samplers;  // by sampler index, each read once
  std::vector<const KeyTrack*> translation(node_count, nullptr), rotation(node_count, nullptr);
  std::vector<std::string> scaled, repeated;
  for (size_t k = 0; k < animation.channels.size(); ++k) {
    const tinygltf::AnimationChannel& channel = animation.channels[k];
    const std::string what = Cat("clip ", QuotedName(name), " channel ", Str(k));
    if (channel.target_node < 0) continue;  // targets something other than a node (an extension's)
    if (channel.target_node >= static_cast<int>(node_count)) {
      return c_.Fail(Cat(what, ": target node ", Str(channel.target_node), " is out of range (the file has ",
                         Str(node_count), " nodes)"));
    }
    if (!on_path[channel.target_node]) continue;  // moves a node the skeleton does not hang from
    const std::string& path = channel.target_path;
    const bool is_translation = path == "translation", is_rotation = path == "rotation", is_scale = path == "scale";
    if (!is_translation && !is_rotation && !is_scale) continue;  // morph weights, or a path some extension adds
    if (channel.sampler < 0 || channel.sampler >= static_cast<int>(animation.samplers.size())) {
      return c_.Fail(Cat(what, ": sampler ", Str(channel.sampler), " is out of range (the clip has ",
                         Str(animation.samplers.size()), ")"));
    }
    auto found = samplers.find(channel.sampler);
    if (found == samplers.end()) {
      Result<KeyTrack> s = ReadSampler(c_, animation, name, channel.sampler, is_rotation ? 4 : 3,
                                      Cat(c_.NodeLabel(channel.target_node), " ", path));
      if (!s) return s.error();
      found = samplers.emplace(channel.sampler, std::move(*s)).first;
    }
    const KeyTrack& s = found->second;
    if (s.width != (is_rotation ? 4 : 3)) {
      return c_.Fail(
          Cat(what, ": sampler ", Str(channel.sampler), " drives both a rotation and a translation or scale"));
    }
    if (is_scale) {
      const bool unit =
          std::all_of(s.values.begin(), s.values.end(), [](double v) { return std::abs(v - 1.0) < 1e-4; });
      if (!unit) scaled.push_back(c_.NodeLabel(channel.target_node));
      continue;
    }
    const KeyTrack*& slot = (is_rotation ? rotation : translation)[channel.target_node];
    if (slot != nullptr) {
      repeated.push_back(Cat(c_.NodeLabel(channel.target_node), " ", path));
      continue;
    }
    slot = &s;
  }
  if (!scaled.empty())
    c_.Warn(Cat("clip ", QuotedName(name), ": animated scale is ignored (a skeleton holds no scale): ", List(scaled)));
  if (!repeated.empty())
    c_.Warn(Cat("clip ", QuotedName(name), ": targets animated twice; the first channel is used: ", List(repeated)));

  std::vector<const KeyTrack*> used;
  for (size_t n = 0; n < node_count; ++n) {
    if (translation[n]) used.push_back(translation[n]);
    if (rotation[n]) used.push_back(rotation[n]);
  }
  double start = 0, end = 0;
  if (used.empty()) {
    c_.Warn(Cat("clip ", QuotedName(name), " moves none of the skeleton's joints; it is one frame of the nodes' pose"));
  } else {
    start = std::numeric_limits<double>::infinity();
    end = -start;
    for (const KeyTrack* s : used) {
      start = std::min(start, s->times.front());
      end = std::max(end, s->times.back());
    }
  }
  const double rate = FrameRate(used);
  const double frames_exact = (end - start) * rate;
  if (frames_exact > static_cast<double>(kMaxFrames)) {
    return c_.Fail(Cat("clip ", QuotedName(name), " lasts ", Num(end - start), " s, ", Num(frames_exact, 10), " frames at ",
                       Num(rate), " Hz; this reader takes at most ", Str(kMaxFrames)));
  }
  // A last key within a thousandth of a frame of a frame's time is that frame (key times are floats).
  const size_t frames = frames_exact > 0 ? static_cast<size_t>(std::ceil(frames_exact - 1e-3)) + 1 : 1;
  if (frames * skin_.joints.size() > kMaxFrameValues) {
    return c_.Fail(Cat("clip ", QuotedName(name), ": ", Str(frames), " frames of ", Str(skin_.joints.size()),
                       " joints is more than this reader holds"));
  }

  Motion motion;
  motion.frame_time = 1.0 / rate;
  motion.joint_count = skin_.joints.size();
  motion.rotations.resize(frames * skin_.joints.size());
  motion.root_positions.resize(frames);
  motion.translated_joint = 0;
  std::vector<Trs> pose(node_count);
  std::vector<dmat4> world(skin_.joints.size());
  std::vector<double> worst_offset(skin_.joints.size(), 0.0);
  for (size_t f = 0; f < frames; ++f) {
    const double t = start + static_cast<double>(f) / rate;
    for (size_t n = 0; n < node_count; ++n) {
      if (!on_path[n]) continue;
      pose[n] = *skin_.local[n];
      if (translation[n]) pose[n].t = SampleVector(*translation[n], t);
      if (rotation[n]) pose[n].r = SampleRotation(*rotation[n], t);
    }
    for (size_t i = 0; i < skin_.joints.size(); ++i) {
      const SkinJoint& j = skin_.joints[i];
      dquat r(1.0, 0.0, 0.0, 0.0);
      dmat4 m(1.0);
      for (const int node : j.path) {
        r = r * pose[node].r;
        m = m * ToMatrix(pose[node]);
      }
      motion.rotations[f * skin_.joints.size() + i] = FromGlm(glm::normalize(r));
      world[i] = j.parent == kNoParent ? m : world[j.parent] * m;
      if (j.parent == kNoParent) {
        motion.root_positions[f] = Vec3(dvec3(m[3]));
      } else {
        // Only the root's translation travels in a frame; the others keep their rest offsets. How
        // far the file's animated translation is from that, in the parent's frame, is reported.
        const dmat3 parent_rotation = NearestRotation(dmat3(world[j.parent]));
        const dvec3 offset = glm::transpose(parent_rotation) * (dvec3(world[i][3]) - dvec3(world[j.parent][3]));
        worst_offset[i] = std::max(worst_offset[i], glm::length(offset - dvec3(skin_.rest[i].offset)));
      }
    }
  }
  std::vector<std::string> moved;
  for (size_t i = 0; i < skin_.joints.size(); ++i) {
    if (worst_offset[i] > 1e-4 + 1e-3 * glm::length(dvec3(skin_.rest[i].offset))) {
      moved.push_back(Cat(QuotedName(skin_.joints[i].name), " (", Num(worst_offset[i]), ")"));
    }
  }
  if (!moved.empty()) {
    c_.Warn(Cat("clip ", QuotedName(name),
                ": translations of joints other than the root are not kept (a frame carries the root's); "
                "these move away from their rest offsets by up to: ",
                List(moved)));
  }
  return motion;
}

Result<CharacterFile> GltfReader::Read(const LoadOptions& options) {
  Result<std::vector<int>> parents = NodeParents(c_);
  if (!parents) return parents.error();
  const std::optional<Humanoid> humanoid = ReadHumanoid(c_);
  Result<int> skin = ChooseSkin(c_, options, humanoid);
  if (!skin) return skin.error();
  Result<SkinSkeleton> read = ReadSkin(c_, *skin, *parents);
  if (!read) return read.error();
  skin_ = std::move(*read);

  // Clip names, in file order; unnamed ones by their index, repeated ones made unique.
  CharacterFile file;
  std::set<std::string> clip_names;
  for (size_t a = 0; a < c_.model.animations.size(); ++a) {
    std::string name = c_.model.animations[a].name.empty() ? Cat("animation ", Str(a)) : c_.model.animations[a].name;
    if (clip_names.count(name) != 0) {
      const std::string unique = Cat(name, " (animation ", Str(a), ")");
      c_.Warn(Cat("two animations are named ", QuotedName(name), "; animation ", Str(a), " is called ", QuotedName(unique)));
      name = unique;
    }
    clip_names.insert(name);
    file.clips.push_back(std::move(name));
  }
  if (options.with_motion && !file.clips.empty()) {
    int chosen = 0;
    if (!options.clip.empty()) {
      const auto it = std::find(file.clips.begin(), file.clips.end(), options.clip);
      if (it == file.clips.end())
        return c_.Fail(Cat("has no clip named ", QuotedName(options.clip), " (clips: ", List(file.clips, 50), ")"));
      chosen = static_cast<int>(it - file.clips.begin());
    }
    Result<Motion> motion = SampleClip(chosen, file.clips[static_cast<size_t>(chosen)]);
    if (!motion) return motion.error();
    file.motion = std::move(*motion);
  }

  std::string name = humanoid && !humanoid->title.empty() ? humanoid->title : c_.model.skins[*skin].name;
  if (name.empty()) name = std::filesystem::path(c_.where).stem().string();
  SkeletonBuilder builder(name);
  builder.SetAxes(CharacterAxes(humanoid));
  for (const Joint& j : skin_.rest) builder.Add(j);
  if (humanoid) {
    std::vector<int> joint_nodes;
    for (const SkinJoint& j : skin_.joints) joint_nodes.push_back(j.node);
    builder.SetRoles(HumanoidRoles(c_, *humanoid, joint_nodes, *skin));
  }
  Result<Skeleton> skeleton = builder.Build(c_.where);
  if (!skeleton) return skeleton.error();
  file.skeleton = std::move(*skeleton);
  return file;
}

}  // namespace

bool IsGltf(std::string_view bytes) {
  if (IsGlb(bytes)) return true;
  if (bytes.substr(0, 3) == "\xEF\xBB\xBF") bytes.remove_prefix(3);
  const size_t open = bytes.find_first_not_of(" \t\r\n");
  if (open == std::string_view::npos || bytes[open] != '{') return false;
  // A JSON object with an "asset" member: the key, then a colon.
  for (size_t at = bytes.find("\"asset\"", open); at != std::string_view::npos; at = bytes.find("\"asset\"", at + 1)) {
    const size_t colon = bytes.find_first_not_of(" \t\r\n", at + 7);
    if (colon != std::string_view::npos && bytes[colon] == ':') return true;
  }
  return false;
}

Result<CharacterFile> ParseGltfCharacter(std::string_view bytes, const std::string& where, const LoadOptions& options) {
  std::vector<std::string> warnings;
  Result<tinygltf::Model> model = LoadModel(bytes, where, options.limits, warnings);
  if (!model) return model.error();
  // A VRM animation (.vrma), or a VRM 1.0 file without a skinned mesh, has a humanoid but no skin: its
  // humanoid bones are the joints (the reader below reads the map again, with its warnings).
  std::vector<std::string> map_warnings;
  if (const std::optional<Humanoid> humanoid = ReadHumanoid(Context{*model, where, map_warnings})) {
    if (std::optional<tinygltf::Skin> skin = HumanoidSkin(*model, *humanoid)) {
      warnings.push_back(Cat(where, ": has no skin; the joints are its VRM humanoid's ", Str(skin->joints.size()),
                             " bones and the nodes between them, in the nodes' pose"));
      model->skins.push_back(std::move(*skin));
    }
  }
  Result<CharacterFile> read = GltfReader(*model, where, warnings).Read(options);
  if (!read) return read.error();
  read->warnings = std::move(warnings);
  return read;
}

}  // namespace animera
