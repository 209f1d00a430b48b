// SPDX-License-Identifier: MIT
#include "io/gltf_writer.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <ostream>
#include <span>
#include <streambuf>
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
// An image that stays outside the file keeps its uri (returning false makes TinyGLTF write the uri as it is).
bool KeepImageUri(const std::string*, const std::string*, const tinygltf::Image*, bool, std::string*, void*) { return false; }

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

Result<tinygltf::Model> LoadModel(const std::string& path, std::vector<std::string>& warnings) {
  Result<std::string> bytes = ReadFile(path);
  if (!bytes) return bytes.error();
  if (bytes->size() > std::numeric_limits<unsigned int>::max()) return MakeError(path + ": too large for glTF (over 4 GiB)");
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&KeepImageBytes, nullptr);
  tinygltf::Model model;
  std::string error, warning;
  const std::string dir = std::filesystem::path(path).parent_path().string();
  const auto size = static_cast<unsigned int>(bytes->size());
  const bool ok = bytes->compare(0, 4, "glTF") == 0
                      ? loader.LoadBinaryFromMemory(&model, &error, &warning,
                                                    reinterpret_cast<const unsigned char*>(bytes->data()), size, dir)
                      : loader.LoadASCIIFromString(&model, &error, &warning, bytes->data(), size, dir);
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
  std::vector<unsigned char>& data = model.buffers[0].data;
  data.reserve(data.size() + 3 * kAlignment + frames * (4 + 16 * tracks + (plan.moved >= 0 ? 12 : 0)));
  const size_t time_offset = Allocate(data, frames * 4);
  const size_t rotation_offset = Allocate(data, frames * tracks * 16);
  const size_t translation_offset = plan.moved >= 0 ? Allocate(data, frames * 12) : 0;

  unsigned char* const times = data.data() + time_offset;
  for (size_t f = 0; f < frames; ++f) {
    const float t = static_cast<float>(static_cast<double>(f) * motion.frame_time);
    std::memcpy(times + 4 * f, &t, 4);
  }
  // Frame by frame, each track's keys are written to their own contiguous run (one accessor per track).
  std::vector<Quat> previous(tracks);
  unsigned char* const rotations = data.data() + rotation_offset;
  unsigned char* const translations = data.data() + translation_offset;
  for (size_t f = 0; f < frames; ++f) {
    const std::span<const Quat> frame = motion.Frame(f);
    for (size_t t = 0; t < tracks; ++t) {
      const Track& track = plan.tracks[t];
      Quat q = plan.change.Rotation(track.copy ? frame[track.joint] : Compose(track, frame));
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

// "node 12" -> 12, for the names the reader gives unnamed nodes; -1 otherwise.
int UnnamedNodeIndex(std::string_view name, size_t nodes) {
  if (name.substr(0, 5) != "node ") return -1;
  long long n = 0;
  if (!ParseInt(name.substr(5), n) || n < 0 || static_cast<size_t>(n) >= nodes) return -1;
  return static_cast<int>(n);
}

// Matches joints to nodes and plans each matched joint's track (gltf_writer.h says how).
Result<Plan> PlanFileTracks(const Skeleton& skeleton, const tinygltf::Model& model, const GltfWriteOptions& options,
                            std::vector<std::string>& warnings) {
  const std::string& where = options.base_file;
  Result<std::vector<int>> parents = NodeParents(model, where);
  if (!parents) return parents.error();
  const std::vector<int>& parent = *parents;

  std::vector<int> skins;
  if (!options.skin.empty()) {
    std::string names;
    for (size_t s = 0; s < model.skins.size(); ++s) {
      if (model.skins[s].name == options.skin) skins.push_back(static_cast<int>(s));
      names += (names.empty() ? "'" : ", '") + model.skins[s].name + "'";
    }
    if (skins.empty()) {
      return MakeError(where + ": no skin named '" + options.skin + "' (" +
                       (model.skins.empty() ? std::string("the file has no skins") : "its skins: " + names) + ")");
    }
  }
  for (size_t s = 0; s < model.skins.size(); ++s) {
    if (std::find(skins.begin(), skins.end(), static_cast<int>(s)) == skins.end()) skins.push_back(static_cast<int>(s));
  }
  std::unordered_map<std::string_view, int> skin_node, any_node;
  const size_t preferred = options.skin.empty() ? skins.size() : 1;
  for (size_t i = 0; i < preferred; ++i) {
    for (int n : model.skins[skins[i]].joints) {
      if (n >= 0 && n < static_cast<int>(model.nodes.size())) skin_node.emplace(model.nodes[n].name, n);
    }
  }
  for (size_t n = 0; n < model.nodes.size(); ++n) any_node.emplace(model.nodes[n].name, static_cast<int>(n));

  std::vector<int> node_of(skeleton.size(), -1), joint_of(model.nodes.size(), -1);
  for (size_t j = 0; j < skeleton.size(); ++j) {
    const std::string& name = skeleton[j].name;
    int node = -1;
    if (auto it = skin_node.find(name); it != skin_node.end()) node = it->second;
    else if (const int n = UnnamedNodeIndex(name, model.nodes.size()); n >= 0) node = n;
    else if (auto at = any_node.find(name); at != any_node.end()) node = at->second;
    if (node < 0) {
      warnings.push_back(where + ": joint '" + name + "': no node of that name; the joint is not animated");
    } else if (joint_of[node] >= 0) {
      warnings.push_back(where + ": joint '" + name + "': its node " + std::to_string(node) + " is joint '" +
                         skeleton[joint_of[node]].name + "''s already; the joint is not animated");
    } else {
      node_of[j] = node;
      joint_of[node] = static_cast<int>(j);
    }
  }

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
    track.fixed_inverse = glm::inverse(fixed);
    track.fixed_inverse_rotation = RotationOf(track.fixed_inverse);
    track.copy = track.path.size() == 1 && AngleBetween(track.fixed_inverse_rotation, glm::dquat(1.0, 0.0, 0.0, 0.0)) == 0.0;
    plan.tracks.push_back(std::move(track));
  }

  // The assumption the keys rest on, checked where it can be: the skeleton's rest pose should be the nodes'
  // pose or the skins' bind pose.
  const RestPose rest = ComputeRestPose(skeleton);
  const std::vector<glm::dmat4> world = NodeWorlds(model, parent);
  const std::vector<std::optional<glm::dmat4>> bind = BindWorlds(model, skins);
  double node_worst = 0, bind_worst = 0;
  int node_joint = -1, bind_joint = -1;
  bool any_bind = false;
  for (const Track& track : plan.tracks) {
    const double to_nodes = AngleBetween(rest.world_rotation[track.joint], RotationOf(world[track.node]));
    if (to_nodes > node_worst) node_worst = to_nodes, node_joint = track.joint;
    if (bind[track.node]) {
      any_bind = true;
      const double to_bind = AngleBetween(rest.world_rotation[track.joint], RotationOf(*bind[track.node]));
      if (to_bind > bind_worst) bind_worst = to_bind, bind_joint = track.joint;
    }
  }
  if (node_worst > kSamePoseRadians && (!any_bind || bind_worst > kSamePoseRadians)) {
    char text[256];
    std::snprintf(text, sizeof text, "the skeleton's rest pose is neither the nodes' pose (joint '%s' differs by %.1f degrees)",
                  skeleton[node_joint].name.c_str(), node_worst * 180 / 3.14159265358979323846);
    std::string message = where + ": " + text;
    if (any_bind) {
      std::snprintf(text, sizeof text, " nor the bind pose (joint '%s' differs by %.1f degrees)",
                    skeleton[bind_joint].name.c_str(), bind_worst * 180 / 3.14159265358979323846);
      message += text;
    }
    warnings.push_back(message + ": the keys assume the skeleton's frames are the nodes' frames (docs/formats.md)");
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

// Collects what TinyGLTF serialises straight into the output string (no stringstream copy).
class StringSink : public std::streambuf {
 public:
  explicit StringSink(std::string& out) : out_(out) {}

 protected:
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    out_.append(s, static_cast<size_t>(n));
    return n;
  }
  int_type overflow(int_type c) override {
    if (!traits_type::eq_int_type(c, traits_type::eof())) out_.push_back(traits_type::to_char_type(c));
    return traits_type::not_eof(c);
  }

 private:
  std::string& out_;
};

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
  tinygltf::Model model;
  Plan plan;
  if (options.base_file.empty()) {
    plan.change = AxisChange::Between(skeleton.axes(), kGltfAxes);
    model = SkeletonModel(skeleton, plan);
  } else {
    Result<tinygltf::Model> loaded = LoadModel(options.base_file, warnings);
    if (!loaded) return loaded.error();
    model = std::move(*loaded);
    Result<Plan> planned = PlanFileTracks(skeleton, model, options, warnings);
    if (!planned) return planned.error();
    plan = std::move(*planned);
    if (model.buffers.empty()) model.buffers.emplace_back();
    model.buffers[0].uri.clear();  // buffer 0 becomes the binary chunk, or a data: URI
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

  tinygltf::TinyGLTF writer;
  writer.SetImageWriter(&KeepImageUri, nullptr);
  const bool binary = options.container == GltfContainer::kBinary;
  out.bytes.reserve(binary ? model.buffers[0].data.size() + 65536 : model.buffers[0].data.size() * 4 / 3 + 65536);
  StringSink sink(out.bytes);
  std::ostream stream(&sink);
  if (!writer.WriteGltfSceneToStream(&model, stream, /*prettyPrint=*/!binary, binary) || !stream) {
    return MakeError("glTF output: TinyGLTF could not serialise the file");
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
