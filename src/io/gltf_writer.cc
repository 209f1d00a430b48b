// SPDX-License-Identifier: MIT
// A character and a clip written as glTF: the model built or read again, the keys laid into buffer 0, the
// file put together (gltf_writer.h).
#include "io/gltf_writer.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <span>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <tiny_gltf.h>

#include "base/text_reader.h"
#include "io/glb.h"
#include "io/gltf_json.h"
#include "io/json_depth.h"
#include "io/gltf_tracks.h"

namespace animera {
namespace {

using gltf::Plan;
using gltf::Track;

// glTF asks for 4 (the size of a float component); 16 also suits SIMD loads of the keys.
constexpr size_t kAlignment = 16;
// Node translations within this (metres, or this fraction of the offset when longer) are the offset.
constexpr double kSamePosition = 1e-5;

std::string Lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// Grows `data` to the next aligned offset plus `bytes` and returns that offset.
size_t Allocate(std::vector<unsigned char>& data, size_t bytes) {
  const size_t offset = (data.size() + kAlignment - 1) / kAlignment * kAlignment;
  data.resize(offset + bytes);
  return offset;
}

int AddBufferView(tinygltf::Model& model, size_t offset, size_t length, std::string name) {
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = offset;
  view.byteLength = length;
  view.name = std::move(name);
  model.bufferViews.push_back(std::move(view));
  return static_cast<int>(model.bufferViews.size() - 1);
}

int AddAccessor(tinygltf::Model& model, int view, size_t offset, size_t count, int type) {
  tinygltf::Accessor accessor;
  accessor.bufferView = view;
  accessor.byteOffset = offset;
  accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  accessor.count = count;
  accessor.type = type;
  model.accessors.push_back(std::move(accessor));
  return static_cast<int>(model.accessors.size() - 1);
}

// glTF animates translation, rotation and scale only, so a node given as a matrix is rewritten as those.
void MatrixToTrs(tinygltf::Node& node) {
  if (node.matrix.size() != 16) return;
  const glm::dmat4 m = gltf::LocalMatrix(node);
  glm::dvec3 scale(glm::length(glm::dvec3(m[0])), glm::length(glm::dvec3(m[1])), glm::length(glm::dvec3(m[2])));
  if (glm::determinant(glm::dmat3(m)) < 0) scale.x = -scale.x;
  const glm::dquat q = gltf::RotationOf(m);
  node.translation = {m[3][0], m[3][1], m[3][2]};
  node.rotation = {q.x, q.y, q.z, q.w};
  node.scale = {scale.x, scale.y, scale.z};
  node.matrix.clear();
}

// Images stay as the file has them: TinyGLTF would decode them to pixels (and re-encode on writing).
bool KeepImageBytes(tinygltf::Image* image, const int, std::string*, std::string*, int, int, const unsigned char* bytes,
                    int size, void*) {
  image->image.assign(bytes, bytes + size);
  image->as_is = true;
  return true;
}

std::string MimeTypeOf(const tinygltf::Image& image) {
  if (!image.mimeType.empty()) return image.mimeType;
  const std::string extension = Lower(std::filesystem::path(image.uri).extension().string());
  if (extension == ".png") return "image/png";
  if (extension == ".jpg" || extension == ".jpeg") return "image/jpeg";
  if (extension == ".webp") return "image/webp";
  if (extension == ".ktx2") return "image/ktx2";
  return {};
}

void AddLines(std::vector<std::string>& out, const std::string& prefix, const std::string& text) {
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = std::min(text.find('\n', start), text.size());
    if (end > start) out.push_back(prefix + text.substr(start, end - start));
    start = end + 1;
  }
}

Result<tinygltf::Model> LoadModel(const std::string& bytes, const std::string& path, std::vector<std::string>& warnings) {
  if (bytes.size() > std::numeric_limits<unsigned int>::max()) return MakeError(path + ": too large for glTF (over 4 GiB)");
  // TinyGLTF follows the JSON's nesting by recursion (json_depth.h), so it is measured first.
  std::string_view json = bytes;
  if (IsGlb(bytes)) {
    Result<GlbChunks> chunks = ReadGlb(bytes, path);
    if (!chunks) return chunks.error();
    json = chunks->json;
  }
  if (MeasureJson(json).depth > kMaxJsonDepth) {
    return MakeError(path + ": its JSON is nested more than " + std::to_string(kMaxJsonDepth) + " deep");
  }
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&KeepImageBytes, nullptr);
  tinygltf::Model model;
  std::string error, warning;
  const std::string dir = std::filesystem::path(path).parent_path().string();
  const auto size = static_cast<unsigned int>(bytes.size());
  const bool ok = IsGlb(bytes)
                      ? loader.LoadBinaryFromMemory(&model, &error, &warning,
                                                    reinterpret_cast<const unsigned char*>(bytes.data()), size, dir)
                      : loader.LoadASCIIFromString(&model, &error, &warning, bytes.data(), size, dir);
  AddLines(warnings, path + ": ", warning);
  if (!ok) {
    while (!error.empty() && (error.back() == '\n' || error.back() == ' ')) error.pop_back();
    return MakeError(path + ": not readable as glTF: " + error);
  }
  return model;
}

Quat Compose(const Track& track, std::span<const Quat> frame) {
  glm::dquat r = track.fixed_inverse_rotation;
  for (int a : track.path) r = r * ToGlmD(frame[a]);
  return FromGlm(glm::normalize(r));
}

glm::dvec3 MovedPosition(const Skeleton& skeleton, const Plan& plan, std::span<const Quat> frame, const Vec3& position) {
  const Track& track = plan.tracks[plan.moved];
  glm::dvec3 p(position);
  if (track.path.size() > 1) {
    // The position in the frame of the track's animated ancestor, through the joints in between.
    glm::dvec3 sum(0.0);
    glm::dquat r(1.0, 0.0, 0.0, 0.0);
    for (size_t i = 0; i + 1 < track.path.size(); ++i) {
      sum += r * glm::dvec3(skeleton[track.path[i]].offset);
      r = r * ToGlmD(frame[track.path[i]]);
    }
    p = sum + r * p;
  }
  const glm::dvec3 converted(plan.change.Position(Vec3(p)));
  return glm::dvec3(track.fixed_inverse * glm::dvec4(converted, 1.0));
}

std::string UniqueAnimationName(const tinygltf::Model& model, const std::string& wanted) {
  const std::string base = wanted.empty() ? std::string("animation") : wanted;
  std::string name = base;
  for (int n = 2;; ++n) {
    const bool taken = std::any_of(model.animations.begin(), model.animations.end(),
                                   [&](const tinygltf::Animation& a) { return a.name == name; });
    if (!taken) return name;
    name = base + " " + std::to_string(n);
  }
}

// The keys, appended to buffer 0, and the animation that plays them.
void AppendAnimation(tinygltf::Model& model, const Skeleton& skeleton, const Motion& motion, const Plan& plan,
                     const std::string& name) {
  const size_t frames = motion.frame_count();
  const size_t tracks = plan.tracks.size();
  // Nodes whose own translation would put them elsewhere than the skeleton's offset (a file whose
  // nodes' pose is not its bind pose in lengths too) are held at the offset by a one-key translation.
  std::vector<std::pair<int, glm::dvec3>> pinned;
  for (size_t t = 0; t < tracks; ++t) {
    const Track& track = plan.tracks[t];
    if (static_cast<int>(t) == plan.moved || track.path.size() != 1) continue;
    const glm::dvec3 offset(plan.change.Position(skeleton[track.joint].offset));
    const glm::dvec3 want(track.fixed_inverse * glm::dvec4(offset, 1.0));
    const glm::dvec3 has(gltf::LocalMatrix(model.nodes[track.node])[3]);
    if (glm::length(want - has) > kSamePosition * std::max(1.0, glm::length(want))) pinned.emplace_back(track.node, want);
  }
  std::vector<unsigned char>& data = model.buffers[0].data;
  data.reserve(data.size() + 5 * kAlignment + frames * (4 + 16 * tracks + (plan.moved >= 0 ? 12 : 0)) + 4 + 12 * pinned.size());
  const size_t time_offset = Allocate(data, frames * 4);
  const size_t rotation_offset = Allocate(data, frames * tracks * 16);
  const size_t translation_offset = plan.moved >= 0 ? Allocate(data, frames * 12) : 0;
  const size_t pin_time_offset = pinned.empty() ? 0 : Allocate(data, 4);  // one key at 0 s (zero-filled)
  const size_t pin_offset = pinned.empty() ? 0 : Allocate(data, 12 * pinned.size());
  for (size_t i = 0; i < pinned.size(); ++i) {
    const glm::dvec3& p = pinned[i].second;
    const float v[3] = {static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z)};
    std::memcpy(data.data() + pin_offset + 12 * i, v, 12);
  }

  unsigned char* const times = data.data() + time_offset;
  for (size_t f = 0; f < frames; ++f) {
    const float t = static_cast<float>(static_cast<double>(f) * motion.frame_time);
    std::memcpy(times + 4 * f, &t, 4);
  }
  // Frame by frame, each track's keys are written to their own contiguous run (one accessor per track).
  std::vector<Quat> previous(tracks);
  const bool convert = !plan.RotationsUnchanged();
  unsigned char* const rotations = data.data() + rotation_offset;
  unsigned char* const translations = data.data() + translation_offset;
  for (size_t f = 0; f < frames; ++f) {
    const std::span<const Quat> frame = motion.Frame(f);
    for (size_t t = 0; t < tracks; ++t) {
      const Track& track = plan.tracks[t];
      Quat q = track.copy ? frame[track.joint] : Compose(track, frame);
      if (convert) q = plan.change.Rotation(q);
      const Quat& p = previous[t];
      if (f > 0 && p.x * q.x + p.y * q.y + p.z * q.z + p.w * q.w < 0) q = Quat{-q.x, -q.y, -q.z, -q.w};
      previous[t] = q;
      const float v[4] = {q.x, q.y, q.z, q.w};
      std::memcpy(rotations + 16 * (t * frames + f), v, 16);
    }
    if (plan.moved >= 0) {
      const glm::dvec3 p = MovedPosition(skeleton, plan, frame, motion.root_positions[f]);
      const float v[3] = {static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z)};
      std::memcpy(translations + 12 * f, v, 12);
    }
  }

  tinygltf::Animation animation;
  animation.name = UniqueAnimationName(model, name);
  const int time_view = AddBufferView(model, time_offset, frames * 4, animation.name + ": times");
  const int time_accessor = AddAccessor(model, time_view, 0, frames, TINYGLTF_TYPE_SCALAR);
  float first = 0, last = 0;
  std::memcpy(&first, times, 4);
  std::memcpy(&last, times + 4 * (frames - 1), 4);
  model.accessors[time_accessor].minValues = {first};
  model.accessors[time_accessor].maxValues = {last};
  const int rotation_view = AddBufferView(model, rotation_offset, frames * tracks * 16, animation.name + ": rotations");
  auto add_channel = [&](int node, int output, const char* path) {
    tinygltf::AnimationSampler sampler;
    sampler.input = time_accessor;
    sampler.output = output;
    sampler.interpolation = "LINEAR";
    animation.samplers.push_back(std::move(sampler));
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(animation.samplers.size() - 1);
    channel.target_node = node;
    channel.target_path = path;
    animation.channels.push_back(std::move(channel));
    MatrixToTrs(model.nodes[node]);
  };
  for (size_t t = 0; t < tracks; ++t) {
    add_channel(plan.tracks[t].node, AddAccessor(model, rotation_view, t * frames * 16, frames, TINYGLTF_TYPE_VEC4), "rotation");
  }
  if (plan.moved >= 0) {
    const int view = AddBufferView(model, translation_offset, frames * 12, animation.name + ": translations");
    add_channel(plan.tracks[plan.moved].node, AddAccessor(model, view, 0, frames, TINYGLTF_TYPE_VEC3), "translation");
  }
  if (!pinned.empty()) {
    const int key = AddAccessor(model, AddBufferView(model, pin_time_offset, 4, animation.name + ": offset time"), 0, 1,
                                TINYGLTF_TYPE_SCALAR);
    model.accessors[key].minValues = model.accessors[key].maxValues = {0.0};
    const int view = AddBufferView(model, pin_offset, 12 * pinned.size(), animation.name + ": offsets");
    for (size_t i = 0; i < pinned.size(); ++i) {
      add_channel(pinned[i].first, AddAccessor(model, view, 12 * i, 1, TINYGLTF_TYPE_VEC3), "translation");
      animation.samplers.back().input = key;
    }
  }
  model.animations.push_back(std::move(animation));
}

// The skeleton as nodes of a new file, in glTF's axes and metres, with a skin of every joint.
tinygltf::Model SkeletonModel(const Skeleton& skeleton, Plan& plan) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "AnimeraMera";
  model.buffers.emplace_back();
  const AxisChange& change = plan.change;
  std::vector<glm::dmat4> world(skeleton.size());
  for (size_t j = 0; j < skeleton.size(); ++j) {
    const Joint& joint = skeleton[j];
    tinygltf::Node node;
    node.name = joint.name;
    const Vec3 t = change.Position(joint.offset);
    const Quat r = change.Rotation(joint.rest_rotation);
    node.translation = {t.x, t.y, t.z};
    if (r != kIdentityQuat) node.rotation = {r.x, r.y, r.z, r.w};
    model.nodes.push_back(std::move(node));
    if (joint.parent != kNoParent) model.nodes[joint.parent].children.push_back(static_cast<int>(j));
    const glm::dmat4 local = glm::translate(glm::dmat4(1.0), glm::dvec3(t)) * glm::mat4_cast(glm::normalize(ToGlmD(r)));
    world[j] = joint.parent == kNoParent ? local : world[joint.parent] * local;
    Track& track = plan.tracks.emplace_back();
    track.joint = track.node = static_cast<int>(j);
    track.path = {static_cast<int>(j)};
  }
  tinygltf::Scene scene;
  scene.name = skeleton.name();
  scene.nodes = {0};
  model.scenes.push_back(std::move(scene));
  model.defaultScene = 0;

  std::vector<unsigned char>& data = model.buffers[0].data;
  const size_t offset = Allocate(data, 64 * skeleton.size());
  for (size_t j = 0; j < skeleton.size(); ++j) {
    const glm::mat4 inverse_bind(glm::inverse(world[j]));
    std::memcpy(data.data() + offset + 64 * j, glm::value_ptr(inverse_bind), 64);
  }
  tinygltf::Skin skin;
  skin.name = skeleton.name().empty() ? std::string("skeleton") : skeleton.name();
  skin.skeleton = 0;
  for (size_t j = 0; j < skeleton.size(); ++j) skin.joints.push_back(static_cast<int>(j));
  skin.inverseBindMatrices = AddAccessor(model, AddBufferView(model, offset, 64 * skeleton.size(), "inverse bind matrices"),
                                         0, skeleton.size(), TINYGLTF_TYPE_MAT4);
  model.skins.push_back(std::move(skin));
  return model;
}

// Images outside the file, or in data: URIs, move into buffer 0 byte for byte, so the file stands alone.
void EmbedImages(tinygltf::Model& model, const std::string& where, std::vector<std::string>& warnings) {
  for (size_t i = 0; i < model.images.size(); ++i) {
    tinygltf::Image& image = model.images[i];
    if (image.bufferView >= 0) continue;
    const std::string mime = MimeTypeOf(image);
    if (image.image.empty() || mime.empty()) {
      warnings.push_back(where + ": image " + std::to_string(i) + " ('" + image.uri.substr(0, 100) +
                         "'): could not be embedded; the output refers to it by the same uri");
      continue;
    }
    std::vector<unsigned char>& data = model.buffers[0].data;
    const size_t offset = Allocate(data, image.image.size());
    std::memcpy(data.data() + offset, image.image.data(), image.image.size());
    image.bufferView = AddBufferView(model, offset, image.image.size(), image.name);
    image.mimeType = mime;
    image.uri.clear();
    std::vector<unsigned char>().swap(image.image);
  }
}

}  // namespace

std::optional<GltfContainer> GltfContainerFor(std::string_view path) {
  const std::string extension = Lower(std::filesystem::path(std::string(path)).extension().string());
  if (extension == ".glb" || extension == ".vrm") return GltfContainer::kBinary;
  if (extension == ".gltf") return GltfContainer::kJson;
  return std::nullopt;
}

Result<GltfBytes> FormatGltf(const Skeleton& skeleton, const Motion* motion, const GltfWriteOptions& options) {
  if (skeleton.empty()) return MakeError("glTF output: the skeleton has no joints");
  if (motion != nullptr && (motion->joint_count != skeleton.size() ||
                            motion->rotations.size() != motion->frame_count() * skeleton.size() ||
                            motion->translated_joint >= skeleton.size())) {
    return MakeError("glTF output: the motion has " + std::to_string(motion->joint_count) + " joints, the skeleton " +
                     std::to_string(skeleton.size()));
  }
  GltfBytes out;
  std::vector<std::string>& warnings = out.report.warnings;
  const bool binary = options.container == GltfContainer::kBinary;
  tinygltf::Model model;
  Plan plan;
  std::string file;                          // the base file's bytes
  std::optional<std::string_view> base_json;  // its JSON (a .glb's JSON chunk); none without a base file
  gltf::BaseCounts base;  // how many views, accessors and animations the base file has
  if (options.base_file.empty()) {
    plan.change = AxisChange::Between(skeleton.axes(), kGltfAxes);
    model = SkeletonModel(skeleton, plan);
  } else {
    Result<std::string> bytes = ReadFile(options.base_file);
    if (!bytes) return bytes.error();
    file = std::move(*bytes);
    base_json = file;
    if (IsGlb(file)) {  // checked before TinyGLTF reads it: see the glTF reader's LoadModel
      Result<GlbChunks> chunks = ReadGlb(file, options.base_file);
      if (!chunks) return chunks.error();
      base_json = chunks->json;
    }
    Result<tinygltf::Model> loaded = LoadModel(file, options.base_file, warnings);
    if (!loaded) return loaded.error();
    model = std::move(*loaded);
    Result<Plan> planned = gltf::PlanFileTracks(skeleton, model, options, warnings);
    if (!planned) return planned.error();
    plan = std::move(*planned);
    base = {model.bufferViews.size(), model.accessors.size(), model.animations.size()};
    if (model.buffers.empty()) model.buffers.emplace_back();
    EmbedImages(model, options.base_file, warnings);
  }
  if (motion != nullptr) {
    for (size_t t = 0; t < plan.tracks.size(); ++t) {
      if (plan.tracks[t].joint == static_cast<int>(motion->translated_joint)) plan.moved = static_cast<int>(t);
    }
    if (motion->frame_count() == 0) {
      warnings.push_back("glTF output: the clip has no frames; no animation is written");
    } else if (plan.tracks.empty()) {
      warnings.push_back("glTF output: no joint has a node; no animation is written");
    } else {
      AppendAnimation(model, skeleton, *motion, plan, options.animation_name);
      out.report.animated_nodes = plan.tracks.size();
    }
  }
  // An empty buffer is no buffer (TinyGLTF cannot even read one back as a data: URI).
  if (model.buffers.size() == 1 && model.buffers[0].data.empty()) model.buffers.clear();

  // The file's own JSON, or a new one for the skeleton, with what the model gained put in.
  const std::string& where = options.base_file.empty() ? std::string("glTF output") : options.base_file;
  Result<std::string> json = gltf::GltfJson(model, base_json, base, binary, where);
  if (!json) return json.error();
  if (binary) {
    std::optional<std::string_view> bin;
    if (!model.buffers.empty()) {
      const std::vector<unsigned char>& data = model.buffers[0].data;
      bin = std::string_view(reinterpret_cast<const char*>(data.data()), data.size());
    }
    out.bytes = WriteGlb(*json, bin);
  } else {
    *json += '\n';
    out.bytes = std::move(*json);
  }
  return out;
}

Result<GltfReport> SaveGltf(const std::string& path, const Skeleton& skeleton, const Motion* motion,
                            const GltfWriteOptions& options) {
  const std::optional<GltfContainer> container = GltfContainerFor(path);
  if (!container) return MakeError(path + ": a glTF file name ends in .glb, .gltf or .vrm");
  GltfWriteOptions with = options;
  with.container = *container;
  Result<GltfBytes> bytes = FormatGltf(skeleton, motion, with);
  if (!bytes) return bytes.error();
  if (Status s = WriteFile(path, bytes->bytes); !s) return s.error();
  return std::move(bytes->report);
}

}  // namespace animera
