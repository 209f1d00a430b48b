// SPDX-License-Identifier: MIT
#include "io/gltf_writer.h"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <span>
#include <unordered_map>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <tiny_gltf.h>

#include "base/text_reader.h"

namespace animera {
namespace {

// glTF asks for 4 (the size of a float component); 16 also suits SIMD loads of the keys.
constexpr size_t kAlignment = 16;
// Rest poses that agree within this are the same pose (float bind matrices carry about 1e-7).
constexpr double kSamePoseRadians = 1e-3;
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

glm::dmat4 LocalMatrix(const tinygltf::Node& node) {
  if (node.matrix.size() == 16) return glm::make_mat4(node.matrix.data());  // column-major, as glTF stores it
  glm::dmat4 m(1.0);
  if (node.translation.size() == 3) m = glm::translate(m, glm::dvec3(node.translation[0], node.translation[1], node.translation[2]));
  if (node.rotation.size() == 4) {
    m = m * glm::mat4_cast(glm::normalize(glm::dquat(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2])));
  }
  if (node.scale.size() == 3) m = glm::scale(m, glm::dvec3(node.scale[0], node.scale[1], node.scale[2]));
  return m;
}

// The rotation of a transform that may carry scale (and a mirror, folded out of the first axis).
glm::dquat RotationOf(const glm::dmat4& m) {
  glm::dmat3 r(m);
  for (int c = 0; c < 3; ++c) r[c] = glm::normalize(r[c]);
  if (glm::determinant(r) < 0) r[0] = -r[0];
  return glm::normalize(glm::quat_cast(r));
}

// glTF animates translation, rotation and scale only, so a node given as a matrix is rewritten as those.
void MatrixToTrs(tinygltf::Node& node) {
  if (node.matrix.size() != 16) return;
  const glm::dmat4 m = LocalMatrix(node);
  glm::dvec3 scale(glm::length(glm::dvec3(m[0])), glm::length(glm::dvec3(m[1])), glm::length(glm::dvec3(m[2])));
  if (glm::determinant(glm::dmat3(m)) < 0) scale.x = -scale.x;
  const glm::dquat q = RotationOf(m);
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
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&KeepImageBytes, nullptr);
  tinygltf::Model model;
  std::string error, warning;
  const std::string dir = std::filesystem::path(path).parent_path().string();
  const auto size = static_cast<unsigned int>(bytes.size());
  const bool ok = bytes.compare(0, 4, "glTF") == 0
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

// Each node's parent (-1 for a scene root); an error for a node listed twice as a child or a cycle.
Result<std::vector<int>> NodeParents(const tinygltf::Model& model, const std::string& where) {
  const int count = static_cast<int>(model.nodes.size());
  std::vector<int> parent(model.nodes.size(), -1);
  for (int n = 0; n < count; ++n) {
    for (int child : model.nodes[n].children) {
      if (child < 0 || child >= count) return MakeError(where + ": node " + std::to_string(n) + " has a child " + std::to_string(child) + " that does not exist");
      if (parent[child] != -1) return MakeError(where + ": node " + std::to_string(child) + " has two parents");
      parent[child] = n;
    }
  }
  for (int n = 0; n < count; ++n) {
    int steps = 0;
    for (int p = parent[n]; p != -1; p = parent[p]) {
      if (++steps > count) return MakeError(where + ": the node hierarchy has a cycle through node " + std::to_string(n));
    }
  }
  return parent;
}

std::vector<glm::dmat4> NodeWorlds(const tinygltf::Model& model, const std::vector<int>& parent) {
  std::vector<glm::dmat4> world(model.nodes.size());
  std::vector<char> done(model.nodes.size(), 0);
  std::vector<int> chain;
  for (size_t i = 0; i < model.nodes.size(); ++i) {
    chain.clear();
    for (int n = static_cast<int>(i); n != -1 && !done[n]; n = parent[n]) chain.push_back(n);
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      const glm::dmat4 local = LocalMatrix(model.nodes[*it]);
      world[*it] = parent[*it] == -1 ? local : world[parent[*it]] * local;
      done[*it] = 1;
    }
  }
  return world;
}

// The bind pose (the inverse of each joint's inverse bind matrix) of every node a skin lists: the skins
// given first, so their matrices win for a node several skins share.
std::vector<std::optional<glm::dmat4>> BindWorlds(const tinygltf::Model& model, const std::vector<int>& skins) {
  std::vector<std::optional<glm::dmat4>> bind(model.nodes.size());
  for (int s : skins) {
    const tinygltf::Skin& skin = model.skins[s];
    const unsigned char* data = nullptr;
    size_t stride = 64;
    if (skin.inverseBindMatrices >= 0 && skin.inverseBindMatrices < static_cast<int>(model.accessors.size())) {
      const tinygltf::Accessor& a = model.accessors[skin.inverseBindMatrices];
      if (a.type != TINYGLTF_TYPE_MAT4 || a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT || a.sparse.isSparse ||
          a.bufferView < 0 || a.bufferView >= static_cast<int>(model.bufferViews.size()) || a.count < skin.joints.size()) {
        continue;
      }
      const tinygltf::BufferView& view = model.bufferViews[a.bufferView];
      if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size())) continue;
      stride = view.byteStride >= 64 ? view.byteStride : 64;
      const size_t start = view.byteOffset + a.byteOffset;
      if (skin.joints.empty() || start + stride * (skin.joints.size() - 1) + 64 > model.buffers[view.buffer].data.size()) continue;
      data = model.buffers[view.buffer].data.data() + start;
    }
    for (size_t i = 0; i < skin.joints.size(); ++i) {
      const int node = skin.joints[i];
      if (node < 0 || node >= static_cast<int>(model.nodes.size()) || bind[node]) continue;
      glm::mat4 inverse_bind(1.0f);  // a skin without matrices binds at identity
      if (data != nullptr) std::memcpy(glm::value_ptr(inverse_bind), data + i * stride, 64);
      bind[node] = glm::inverse(glm::dmat4(inverse_bind));
    }
  }
  return bind;
}

// One animated node: the joints whose local rotations compose into its rotation, and the fixed nodes
// between it and the node of the nearest animated ancestor joint (gltf_writer.h).
struct Track {
  int joint = 0;
  int node = 0;
  std::vector<int> path;              // skeleton joints, the one nearest that ancestor first; ends with `joint`
  glm::dmat4 fixed_inverse{1.0};      // C^-1
  glm::dquat fixed_inverse_rotation{1.0, 0.0, 0.0, 0.0};
  bool copy = true;                   // the key is the joint's own local rotation (path {joint}, C identity)
};

struct Plan {
  std::vector<Track> tracks;
  int moved = -1;                     // the track whose node takes Motion::root_positions, or -1
  AxisChange change;                  // skeleton coordinates to the file's
  // The change leaves rotations as they are (the same axes, perhaps another unit): keys are copied.
  bool RotationsUnchanged() const {
    return change.identity || (change.determinant == 1.0f && change.orthogonal == glm::mat3(1.0f));
  }
};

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
    const glm::dvec3 has(LocalMatrix(model.nodes[track.node])[3]);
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

// The name the glTF reader gives a node's joint: the node's name, or "node N" for an unnamed one.
std::string NodeLabel(const tinygltf::Model& model, int node) {
  const std::string& name = model.nodes[node].name;
  return name.empty() ? "node " + std::to_string(node) : name;
}

// The node a name made unique by the reader stands for: "LABEL_N" (or "LABEL_N_K" after a second
// clash) is node N when N's label is LABEL; -1 otherwise.
int NodeOfUniqueName(const tinygltf::Model& model, std::string_view name) {
  for (int clash = 0; clash < 2; ++clash) {
    const size_t underscore = name.rfind('_');
    if (underscore == std::string_view::npos) return -1;
    long long n = 0;
    if (!ParseInt(name.substr(underscore + 1), n)) return -1;
    if (n >= 0 && static_cast<size_t>(n) < model.nodes.size()) {
      const std::string label = NodeLabel(model, static_cast<int>(n));
      if (name.substr(0, underscore) == label) return static_cast<int>(n);
    }
    name = name.substr(0, underscore);  // "LABEL_N_K": try again without "_K"
  }
  return -1;
}

// Which node each joint drives (-1: none), the way the glTF reader names joints after nodes: a name
// that is exactly one node's label among the preferred skins' joints is that node; then names the
// reader made unique ("LABEL_N"); then the first node not yet taken whose label is the name, the
// preferred skins' joints first.
std::vector<int> MatchJoints(const Skeleton& skeleton, const tinygltf::Model& model, const std::vector<int>& preferred_skins,
                             const std::string& where, std::vector<std::string>& warnings) {
  std::vector<int> candidates;  // preferred skins' joints in skin order, then every node
  for (int s : preferred_skins) {
    for (int n : model.skins[s].joints) {
      if (n >= 0 && n < static_cast<int>(model.nodes.size())) candidates.push_back(n);
    }
  }
  const size_t skin_candidates = candidates.size();
  for (size_t n = 0; n < model.nodes.size(); ++n) candidates.push_back(static_cast<int>(n));
  std::unordered_map<std::string, std::vector<int>> by_label;  // label -> candidate nodes, in order
  std::unordered_map<std::string, size_t> skin_label_count;
  for (size_t i = 0; i < candidates.size(); ++i) {
    std::string label = NodeLabel(model, candidates[i]);
    if (i < skin_candidates) ++skin_label_count[label];
    by_label[std::move(label)].push_back(candidates[i]);
  }
  std::vector<int> node_of(skeleton.size(), -1);
  std::vector<char> taken(model.nodes.size(), 0);
  const auto take = [&](size_t joint, int node) {
    node_of[joint] = node;
    taken[node] = 1;
  };
  for (size_t j = 0; j < skeleton.size(); ++j) {
    const auto it = by_label.find(skeleton[j].name);
    if (it != by_label.end() && skin_label_count[skeleton[j].name] == 1 && !taken[it->second.front()]) take(j, it->second.front());
  }
  for (size_t j = 0; j < skeleton.size(); ++j) {
    if (node_of[j] >= 0) continue;
    const int n = NodeOfUniqueName(model, skeleton[j].name);
    if (n >= 0 && !taken[n]) take(j, n);
  }
  for (size_t j = 0; j < skeleton.size(); ++j) {
    if (node_of[j] >= 0) continue;
    if (const auto it = by_label.find(skeleton[j].name); it != by_label.end()) {
      for (int n : it->second) {
        if (!taken[n]) {
          take(j, n);
          break;
        }
      }
    }
    if (node_of[j] < 0) {
      warnings.push_back(where + ": joint '" + skeleton[j].name + "': no node of that name is left; the joint is not animated");
    }
  }
  return node_of;
}

// The rigid part (rotation and translation) of a transform that may carry scale.
glm::dmat4 RigidOf(const glm::dmat4& m) {
  glm::dmat4 rigid = glm::mat4_cast(RotationOf(m));
  rigid[3] = m[3];
  return rigid;
}

// Matches joints to nodes and plans each matched joint's track (gltf_writer.h says how).
Result<Plan> PlanFileTracks(const Skeleton& skeleton, const tinygltf::Model& model, const GltfWriteOptions& options,
                            std::vector<std::string>& warnings) {
  const std::string& where = options.base_file;
  Result<std::vector<int>> parents = NodeParents(model, where);
  if (!parents) return parents.error();
  const std::vector<int>& parent = *parents;

  // The skin asked for (by name, or "skin N" as the reader calls an unnamed one), else every skin.
  std::vector<int> skins;
  std::string names;
  for (size_t s = 0; s < model.skins.size(); ++s) {
    const std::string label = model.skins[s].name.empty() ? "skin " + std::to_string(s) : model.skins[s].name;
    if (options.skin.empty() || label == options.skin) skins.push_back(static_cast<int>(s));
    names += (names.empty() ? "'" : ", '") + label + "'";
  }
  if (!options.skin.empty() && skins.empty()) {
    return MakeError(where + ": no skin named '" + options.skin + "' (" +
                     (model.skins.empty() ? std::string("the file has no skins") : "its skins: " + names) + ")");
  }
  const std::vector<int> node_of = MatchJoints(skeleton, model, skins, where, warnings);
  std::vector<int> joint_of(model.nodes.size(), -1);
  for (size_t j = 0; j < skeleton.size(); ++j) {
    if (node_of[j] >= 0) joint_of[node_of[j]] = static_cast<int>(j);
  }
  const std::vector<glm::dmat4> world = NodeWorlds(model, parent);

  Plan plan;
  plan.change = AxisChange::Between(skeleton.axes(), AxisConvention{skeleton.axes().up, skeleton.axes().forward,
                                                                     skeleton.axes().handedness, 1.0});
  for (size_t j = 0; j < skeleton.size(); ++j) {
    if (node_of[j] < 0) continue;
    Track track;
    track.joint = static_cast<int>(j);
    track.node = node_of[j];
    glm::dmat4 fixed(1.0);
    int k = kNoParent;
    for (int p = parent[track.node]; p != -1; p = parent[p]) {
      if (joint_of[p] >= 0) {
        k = joint_of[p];
        break;
      }
      fixed = LocalMatrix(model.nodes[p]) * fixed;
    }
    if (k != kNoParent && (k == track.joint || !skeleton.IsAncestorOrSelf(k, track.joint))) {
      warnings.push_back(where + ": joint '" + skeleton[j].name + "': its node lies below joint '" + skeleton[k].name +
                         "''s node, which is not its ancestor in the skeleton; the joint is not animated");
      continue;
    }
    for (int a = track.joint; a != k; a = skeleton[a].parent) track.path.push_back(a);
    std::reverse(track.path.begin(), track.path.end());
    // Joint k's frame is its node's world frame without the node's scale (the skeleton's frames are
    // rigid), so a position in k's frame reaches the node through that scale undone, then C^-1.
    const glm::dmat4 k_scale = k == kNoParent ? glm::dmat4(1.0)
                                              : glm::inverse(world[node_of[k]]) * RigidOf(world[node_of[k]]);
    track.fixed_inverse = glm::inverse(fixed) * k_scale;
    track.fixed_inverse_rotation = RotationOf(glm::inverse(fixed));
    track.copy = track.path.size() == 1 && AngleBetween(track.fixed_inverse_rotation, glm::dquat(1.0, 0.0, 0.0, 0.0)) == 0.0;
    plan.tracks.push_back(std::move(track));
  }

  // The assumption the keys rest on, checked where it can be: each joint's rest pose should be its node's
  // pose or its bind pose.
  const RestPose rest = ComputeRestPose(skeleton);
  const std::vector<std::optional<glm::dmat4>> bind = BindWorlds(model, skins);
  double worst = 0;
  int worst_joint = -1;
  for (const Track& track : plan.tracks) {
    double angle = AngleBetween(rest.world_rotation[track.joint], RotationOf(world[track.node]));
    if (bind[track.node]) angle = std::min(angle, AngleBetween(rest.world_rotation[track.joint], RotationOf(*bind[track.node])));
    if (angle > worst) worst = angle, worst_joint = track.joint;
  }
  if (worst > kSamePoseRadians) {
    char degrees[32];
    std::snprintf(degrees, sizeof degrees, "%.1f", worst * 180 / 3.14159265358979323846);
    warnings.push_back(where + ": joint '" + skeleton[worst_joint].name + "': its rest rotation is " + degrees +
                       " degrees from both its node's and its bind pose (and the worst of the joints): the keys "
                       "assume the skeleton's frames are the nodes' frames (docs/formats.md, glTF output)");
  }
  return plan;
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

// ---------------------------------------------------------------------------------------------------
// The file's own JSON, edited in place. TinyGLTF's model drops what its Value cannot hold (empty arrays
// and objects, nulls, integers past 32 bits, in extensions and extras: a VRM 0.x file's empty
// materialProperties among them) and keeps no original text of the top level's extensions, so a file
// written back from it would not be the file. The JSON is kept as parsed text instead, every number and
// string as written, and only what the animation needs is added or changed.

// An object's members are a struct of their own, not std::pair<std::string, Json>: with libstdc++ 12,
// Clang (the fuzz build, docs/fuzzing.md) cannot instantiate that pair while Json is incomplete, as
// Json's own default constructor needs it. Json's functions are defined after JsonMember, since each
// makes or destroys a Json and Clang instantiates vector's constexpr destructor where it is used.
struct JsonMember;

struct Json {
  enum class Kind { kLiteral, kString, kArray, kObject };
  Kind kind = Kind::kLiteral;
  std::string text;                                       // a literal (number, true, false, null) as written; a string's raw contents
  std::vector<Json> items;                                // array
  std::vector<JsonMember> members;                        // object: raw keys, in file order

  static Json Literal(std::string text);
  static Json Array();
  static Json Object();
  static Json String(std::string_view text);
  static Json Number(double v);
  static Json Number(size_t v);
  static Json Numbers(const std::vector<double>& values);

  Json* Find(std::string_view key);
  Json& Set(std::string_view key, Json value);
  void Erase(std::string_view key);
  // The array member `key`, made one when missing.
  Json& ArrayMember(std::string_view key);
};

struct JsonMember {
  std::string key;
  Json value;
};

Json Json::Literal(std::string text) { return Json{Kind::kLiteral, std::move(text), {}, {}}; }
Json Json::Array() { return Json{Kind::kArray, {}, {}, {}}; }
Json Json::Object() { return Json{Kind::kObject, {}, {}, {}}; }
Json Json::String(std::string_view text) {
  Json j{Kind::kString, {}, {}, {}};
  for (const char c : text) {
    if (c == '"' || c == '\\') {
      j.text += '\\';
      j.text += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
      j.text += escaped;
    } else {
      j.text += c;
    }
  }
  return j;
}
Json Json::Number(double v) {
  char text[32];
  const auto end = std::to_chars(text, text + sizeof text, v).ptr;  // the shortest text that reads back as v
  return Literal(std::string(text, end));
}
Json Json::Number(size_t v) { return Literal(std::to_string(v)); }
Json Json::Numbers(const std::vector<double>& values) {
  Json a = Array();
  for (double v : values) a.items.push_back(Number(v));
  return a;
}
Json* Json::Find(std::string_view key) {
  for (JsonMember& m : members) {
    if (m.key == key) return &m.value;
  }
  return nullptr;
}
Json& Json::Set(std::string_view key, Json value) {
  if (Json* found = Find(key)) return *found = std::move(value);
  members.push_back(JsonMember{std::string(key), std::move(value)});
  return members.back().value;
}
void Json::Erase(std::string_view key) {
  members.erase(std::remove_if(members.begin(), members.end(), [&](const JsonMember& m) { return m.key == key; }),
                members.end());
}
Json& Json::ArrayMember(std::string_view key) {
  Json* found = Find(key);
  return found != nullptr && found->kind == Kind::kArray ? *found : Set(key, Array());
}

class JsonParser {
 public:
  JsonParser(std::string_view text, const std::string& where) : text_(text), where_(where) {}

  Result<Json> Document() {
    Json value;
    if (!Value(value, 0)) return MakeError(error_);
    SkipSpace();
    if (at_ != text_.size()) return Fail("text after the JSON document");
    return value;
  }

 private:
  static constexpr int kMaxDepth = 512;

  void SkipSpace() {
    while (at_ < text_.size() && (text_[at_] == ' ' || text_[at_] == '\t' || text_[at_] == '\n' || text_[at_] == '\r')) ++at_;
  }
  Error Fail(const std::string& what) {
    error_ = where_ + ": JSON at byte " + std::to_string(at_) + ": " + what;
    return MakeError(error_);
  }
  bool String(std::string& out) {
    const size_t start = ++at_;  // past the opening quote
    while (at_ < text_.size() && text_[at_] != '"') at_ += text_[at_] == '\\' ? 2 : 1;
    if (at_ >= text_.size()) return Fail("a string does not end"), false;
    out.assign(text_.substr(start, at_ - start));
    ++at_;
    return true;
  }
  bool Value(Json& out, int depth) {
    if (depth > kMaxDepth) return Fail("nested more than 512 deep"), false;
    SkipSpace();
    if (at_ >= text_.size()) return Fail("the document ends where a value should be"), false;
    const char c = text_[at_];
    if (c == '"') {
      out.kind = Json::Kind::kString;
      return String(out.text);
    }
    if (c == '[' || c == '{') {
      const bool object = c == '{';
      out.kind = object ? Json::Kind::kObject : Json::Kind::kArray;
      ++at_;
      SkipSpace();
      if (at_ < text_.size() && text_[at_] == (object ? '}' : ']')) return ++at_, true;
      for (;;) {
        Json item;
        std::string key;
        if (object) {
          SkipSpace();
          if (at_ >= text_.size() || text_[at_] != '"') return Fail("an object member needs a string key"), false;
          if (!String(key)) return false;
          SkipSpace();
          if (at_ >= text_.size() || text_[at_] != ':') return Fail("a key needs a ':'"), false;
          ++at_;
        }
        if (!Value(item, depth + 1)) return false;
        if (object) out.members.push_back(JsonMember{std::move(key), std::move(item)});
        else out.items.push_back(std::move(item));
        SkipSpace();
        if (at_ < text_.size() && text_[at_] == ',') {
          ++at_;
          continue;
        }
        if (at_ < text_.size() && text_[at_] == (object ? '}' : ']')) return ++at_, true;
        return Fail(object ? "expected ',' or '}'" : "expected ',' or ']'"), false;
      }
    }
    const size_t start = at_;
    while (at_ < text_.size() && std::string_view("+-.0123456789eEtruefalsn").find(text_[at_]) != std::string_view::npos) ++at_;
    if (at_ == start) return Fail(std::string("unexpected '") + c + "'"), false;
    out.kind = Json::Kind::kLiteral;
    out.text.assign(text_.substr(start, at_ - start));
    return true;
  }

  std::string_view text_;
  const std::string& where_;
  size_t at_ = 0;
  std::string error_;
};

// Compact (indent < 0) or indented by `indent` spaces a level; arrays of plain values stay on one line.
void WriteJson(const Json& v, std::string& out, int indent, int depth = 0) {
  const auto newline = [&](int level) {
    if (indent < 0) return;
    out += '\n';
    out.append(static_cast<size_t>(indent * level), ' ');
  };
  switch (v.kind) {
    case Json::Kind::kLiteral:
      out += v.text;
      return;
    case Json::Kind::kString:
      out += '"';
      out += v.text;
      out += '"';
      return;
    case Json::Kind::kArray: {
      const bool flat = std::all_of(v.items.begin(), v.items.end(), [](const Json& i) { return i.kind == Json::Kind::kLiteral; });
      out += '[';
      for (size_t i = 0; i < v.items.size(); ++i) {
        if (i > 0) out += indent >= 0 && flat ? ", " : ",";
        if (!flat) newline(depth + 1);
        WriteJson(v.items[i], out, indent, depth + 1);
      }
      if (!flat && !v.items.empty()) newline(depth);
      out += ']';
      return;
    }
    case Json::Kind::kObject:
      out += '{';
      for (size_t i = 0; i < v.members.size(); ++i) {
        if (i > 0) out += ',';
        newline(depth + 1);
        out += '"';
        out += v.members[i].key;
        out += indent >= 0 ? "\": " : "\":";
        WriteJson(v.members[i].value, out, indent, depth + 1);
      }
      if (!v.members.empty()) newline(depth);
      out += '}';
      return;
  }
}

// Appends `data` in base64 (RFC 4648, padded) to `out`.
void AppendBase64(std::string& out, const std::vector<unsigned char>& data) {
  static constexpr char kDigits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const size_t start = out.size();
  out.resize(start + (data.size() + 2) / 3 * 4);
  char* p = out.data() + start;
  size_t i = 0;
  for (; i + 2 < data.size(); i += 3, p += 4) {
    const uint32_t v = (uint32_t{data[i]} << 16) | (uint32_t{data[i + 1]} << 8) | data[i + 2];
    p[0] = kDigits[v >> 18], p[1] = kDigits[(v >> 12) & 63], p[2] = kDigits[(v >> 6) & 63], p[3] = kDigits[v & 63];
  }
  if (i < data.size()) {
    const uint32_t v = (uint32_t{data[i]} << 16) | (i + 1 < data.size() ? uint32_t{data[i + 1]} << 8 : 0);
    p[0] = kDigits[v >> 18], p[1] = kDigits[(v >> 12) & 63];
    p[2] = i + 1 < data.size() ? kDigits[(v >> 6) & 63] : '=';
    p[3] = '=';
  }
}

// A data: URI of the bytes, as a JSON string (base64 needs no escaping).
Json DataUri(const std::vector<unsigned char>& data) {
  Json uri = Json::String("data:application/octet-stream;base64,");
  AppendBase64(uri.text, data);
  return uri;
}

uint32_t ReadU32(std::string_view bytes, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, bytes.data() + at, 4);  // GLB is little-endian, as is every host this builds for
  return v;
}

// The JSON text of a .gltf, or of a .glb's JSON chunk.
Result<std::string_view> JsonText(std::string_view bytes, const std::string& where) {
  if (bytes.substr(0, 4) != "glTF") return bytes;
  if (bytes.size() < 20 || ReadU32(bytes, 16) != 0x4E4F534A) return MakeError(where + ": a .glb whose first chunk is not JSON");
  const uint32_t length = ReadU32(bytes, 12);
  if (length > bytes.size() - 20) return MakeError(where + ": its JSON chunk runs past the end of the file");
  return bytes.substr(20, length);
}

void AppendU32(std::string& out, uint32_t v) {
  char b[4];
  std::memcpy(b, &v, 4);
  out.append(b, 4);
}

// A .glb: the header, the JSON chunk padded with spaces, the binary chunk (buffer 0) padded with zeros.
std::string Glb(const std::string& json, const std::vector<unsigned char>* bin) {
  const size_t json_padded = (json.size() + 3) / 4 * 4;
  const size_t bin_padded = bin != nullptr ? (bin->size() + 3) / 4 * 4 : 0;
  const size_t total = 12 + 8 + json_padded + (bin != nullptr ? 8 + bin_padded : 0);
  std::string out;
  out.reserve(total);
  out += "glTF";
  AppendU32(out, 2);
  AppendU32(out, static_cast<uint32_t>(total));
  AppendU32(out, static_cast<uint32_t>(json_padded));
  AppendU32(out, 0x4E4F534A);  // "JSON"
  out += json;
  out.append(json_padded - json.size(), ' ');
  if (bin != nullptr) {
    AppendU32(out, static_cast<uint32_t>(bin_padded));
    AppendU32(out, 0x004E4942);  // "BIN\0"
    out.append(reinterpret_cast<const char*>(bin->data()), bin->size());
    out.append(bin_padded - bin->size(), '\0');
  }
  return out;
}

std::string_view TypeName(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return "SCALAR";
    case TINYGLTF_TYPE_VEC3: return "VEC3";
    case TINYGLTF_TYPE_VEC4: return "VEC4";
    default: return "MAT4";
  }
}

// Puts what the model gained into the file's JSON: buffer 0 (now holding the new data; the binary chunk
// of a .glb, else a data: URI) and the other buffers (as data: URIs, so the output stands alone wherever
// it is written), images moved into buffer 0, animated nodes rewritten from a matrix to TRS, and the
// buffer views, accessors and animation appended after the file's own.
Status EditJson(Json& doc, const tinygltf::Model& model, size_t views, size_t accessors, size_t animations, bool binary,
                const std::string& where) {
  if (doc.kind != Json::Kind::kObject) return MakeError(where + ": its JSON is not an object");
  if (!model.buffers.empty()) {
    Json& buffers = doc.ArrayMember("buffers");
    while (buffers.items.size() < model.buffers.size()) buffers.items.push_back(Json::Object());
    for (size_t b = 0; b < model.buffers.size(); ++b) {
      Json& buffer = buffers.items[b];
      if (buffer.kind != Json::Kind::kObject) return MakeError(where + ": buffer " + std::to_string(b) + " is not an object");
      buffer.Set("byteLength", Json::Number(model.buffers[b].data.size()));
      if (b == 0 && binary) {
        buffer.Erase("uri");
      } else {
        buffer.Set("uri", DataUri(model.buffers[b].data));
      }
    }
  }
  Json* images = doc.Find("images");
  for (size_t i = 0; images != nullptr && i < model.images.size() && i < images->items.size(); ++i) {
    Json& image = images->items[i];
    if (model.images[i].bufferView < 0 || image.kind != Json::Kind::kObject || image.Find("bufferView") != nullptr) continue;
    image.Erase("uri");
    image.Set("bufferView", Json::Number(static_cast<size_t>(model.images[i].bufferView)));
    image.Set("mimeType", Json::String(model.images[i].mimeType));
  }
  Json* nodes = doc.Find("nodes");
  for (size_t n = 0; nodes != nullptr && n < model.nodes.size() && n < nodes->items.size(); ++n) {
    Json& node = nodes->items[n];
    if (!model.nodes[n].matrix.empty() || node.kind != Json::Kind::kObject || node.Find("matrix") == nullptr) continue;
    node.Erase("matrix");
    node.Set("translation", Json::Numbers(model.nodes[n].translation));
    node.Set("rotation", Json::Numbers(model.nodes[n].rotation));
    node.Set("scale", Json::Numbers(model.nodes[n].scale));
  }
  if (model.bufferViews.size() > views) {
    Json& out = doc.ArrayMember("bufferViews");
    if (out.items.size() != views) return MakeError(where + ": its bufferViews are not the ones TinyGLTF read");
    for (size_t v = views; v < model.bufferViews.size(); ++v) {
      const tinygltf::BufferView& view = model.bufferViews[v];
      Json& j = out.items.emplace_back(Json::Object());
      j.Set("buffer", Json::Number(static_cast<size_t>(view.buffer)));
      j.Set("byteOffset", Json::Number(view.byteOffset));
      j.Set("byteLength", Json::Number(view.byteLength));
      if (!view.name.empty()) j.Set("name", Json::String(view.name));
    }
  }
  if (model.accessors.size() > accessors) {
    Json& out = doc.ArrayMember("accessors");
    if (out.items.size() != accessors) return MakeError(where + ": its accessors are not the ones TinyGLTF read");
    for (size_t a = accessors; a < model.accessors.size(); ++a) {
      const tinygltf::Accessor& accessor = model.accessors[a];
      Json& j = out.items.emplace_back(Json::Object());
      j.Set("bufferView", Json::Number(static_cast<size_t>(accessor.bufferView)));
      if (accessor.byteOffset != 0) j.Set("byteOffset", Json::Number(accessor.byteOffset));
      j.Set("componentType", Json::Number(static_cast<size_t>(accessor.componentType)));
      j.Set("count", Json::Number(accessor.count));
      j.Set("type", Json::String(TypeName(accessor.type)));
      if (!accessor.minValues.empty()) j.Set("min", Json::Numbers(accessor.minValues));
      if (!accessor.maxValues.empty()) j.Set("max", Json::Numbers(accessor.maxValues));
    }
  }
  if (model.animations.size() > animations) {
    Json& out = doc.ArrayMember("animations");
    if (out.items.size() != animations) return MakeError(where + ": its animations are not the ones TinyGLTF read");
    for (size_t a = animations; a < model.animations.size(); ++a) {
      const tinygltf::Animation& animation = model.animations[a];
      Json& j = out.items.emplace_back(Json::Object());
      j.Set("name", Json::String(animation.name));
      Json& channels = j.Set("channels", Json::Array());
      for (const tinygltf::AnimationChannel& c : animation.channels) {
        Json& channel = channels.items.emplace_back(Json::Object());
        channel.Set("sampler", Json::Number(static_cast<size_t>(c.sampler)));
        Json& target = channel.Set("target", Json::Object());
        target.Set("node", Json::Number(static_cast<size_t>(c.target_node)));
        target.Set("path", Json::String(c.target_path));
      }
      Json& samplers = j.Set("samplers", Json::Array());
      for (const tinygltf::AnimationSampler& s : animation.samplers) {
        Json& sampler = samplers.items.emplace_back(Json::Object());
        sampler.Set("input", Json::Number(static_cast<size_t>(s.input)));
        sampler.Set("interpolation", Json::String(s.interpolation));
        sampler.Set("output", Json::Number(static_cast<size_t>(s.output)));
      }
    }
  }
  return Ok{};
}

// The JSON of a new file holding the skeleton the model was made of (SkeletonModel): its asset, scene,
// nodes and skin; EditJson adds the rest.
Json SkeletonJson(const tinygltf::Model& model) {
  Json doc = Json::Object();
  Json& asset = doc.Set("asset", Json::Object());
  asset.Set("generator", Json::String(model.asset.generator));
  asset.Set("version", Json::String(model.asset.version));
  doc.Set("scene", Json::Number(size_t{0}));
  Json& scene = doc.Set("scenes", Json::Array()).items.emplace_back(Json::Object());
  if (!model.scenes[0].name.empty()) scene.Set("name", Json::String(model.scenes[0].name));
  scene.Set("nodes", Json::Literal("[0]"));
  Json& nodes = doc.Set("nodes", Json::Array());
  for (const tinygltf::Node& n : model.nodes) {
    Json& node = nodes.items.emplace_back(Json::Object());
    node.Set("name", Json::String(n.name));
    if (!n.children.empty()) {
      Json& children = node.Set("children", Json::Array());
      for (int c : n.children) children.items.push_back(Json::Number(static_cast<size_t>(c)));
    }
    node.Set("translation", Json::Numbers(n.translation));
    if (!n.rotation.empty()) node.Set("rotation", Json::Numbers(n.rotation));
  }
  Json& skin = doc.Set("skins", Json::Array()).items.emplace_back(Json::Object());
  const tinygltf::Skin& s = model.skins[0];
  skin.Set("name", Json::String(s.name));
  skin.Set("inverseBindMatrices", Json::Number(static_cast<size_t>(s.inverseBindMatrices)));
  skin.Set("skeleton", Json::Number(static_cast<size_t>(s.skeleton)));
  Json& joints = skin.Set("joints", Json::Array());
  for (int j : s.joints) joints.items.push_back(Json::Number(static_cast<size_t>(j)));
  return doc;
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
  std::string file;  // the base file's bytes
  size_t views = 0, accessors = 0, animations = 0;  // how many the base file has
  if (options.base_file.empty()) {
    plan.change = AxisChange::Between(skeleton.axes(), kGltfAxes);
    model = SkeletonModel(skeleton, plan);
  } else {
    Result<std::string> bytes = ReadFile(options.base_file);
    if (!bytes) return bytes.error();
    file = std::move(*bytes);
    Result<tinygltf::Model> loaded = LoadModel(file, options.base_file, warnings);
    if (!loaded) return loaded.error();
    model = std::move(*loaded);
    Result<Plan> planned = PlanFileTracks(skeleton, model, options, warnings);
    if (!planned) return planned.error();
    plan = std::move(*planned);
    views = model.bufferViews.size(), accessors = model.accessors.size(), animations = model.animations.size();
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
  Json doc;
  size_t json_size = 65536;
  const std::string& where = options.base_file.empty() ? std::string("glTF output") : options.base_file;
  if (options.base_file.empty()) {
    doc = SkeletonJson(model);
  } else {
    Result<std::string_view> text = JsonText(file, where);
    if (!text) return text.error();
    Result<Json> parsed = JsonParser(*text, where).Document();
    if (!parsed) return parsed.error();
    doc = std::move(*parsed);
    json_size += text->size();
  }
  if (Status s = EditJson(doc, model, views, accessors, animations, binary, where); !s) return s.error();
  std::string json;
  json.reserve(json_size + (binary || model.buffers.empty() ? 0 : model.buffers[0].data.size() * 4 / 3));
  WriteJson(doc, json, binary ? -1 : 2);
  if (binary) {
    out.bytes = Glb(json, model.buffers.empty() ? nullptr : &model.buffers[0].data);
  } else {
    json += '\n';
    out.bytes = std::move(json);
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
