// SPDX-License-Identifier: MIT
#include "io/scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <span>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/scene.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>

#include "base/text_reader.h"
#include "io/key_sampling.h"

namespace animera {
namespace {

using glm::dmat3;
using glm::dmat4;
using glm::dquat;
using glm::dvec3;

constexpr std::string_view kBinaryMagic{"Kaydara FBX Binary  \0", 21};
// assimp names the nodes it makes for one FBX model's transform components "<model>_$AssimpFbx$_<component>".
constexpr std::string_view kHelperTag = "_$AssimpFbx$_";

// Guards against files that would take more memory than any character needs.
constexpr size_t kMaxFrames = 1'000'000;
constexpr size_t kMaxSamples = 20'000'000;  // frames times joints: 320 MB of rotations
constexpr size_t kMaxNames = 8;             // joints named in one warning

// Differences below these are the same pose (radians; a fraction of the offset, at least of one unit).
constexpr double kPoseAngle = 1e-4;
constexpr double kPoseLength = 1e-4;
constexpr double kScaleTolerance = 1e-4;

std::string NameList(const std::vector<std::string>& names) {
  std::string out;
  for (size_t i = 0; i < names.size() && i < kMaxNames; ++i) out += (i ? ", " : "") + names[i];
  if (names.size() > kMaxNames) out += " and " + std::to_string(names.size() - kMaxNames) + " more";
  return out;
}

std::string Number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", value);
  return text;
}

std::string_view SkipBomAndSpace(std::string_view text) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  const size_t start = text.find_first_not_of(" \t\r\n");
  return start == std::string_view::npos ? std::string_view() : text.substr(start);
}

dmat4 FromAssimp(const aiMatrix4x4& m) {
  // assimp stores rows (a1 a2 a3 a4 first, the translation in a4 b4 c4); glm stores columns. Both multiply
  // column vectors.
  dmat4 r(1.0);
  for (int row = 0; row < 4; ++row) {
    for (int col = 0; col < 4; ++col) r[col][row] = m[row][col];
  }
  return r;
}

// The same rotation with w >= 0, so that files and printouts read the same way every time.
Quat Canonical(const dquat& q) {
  const dquat n = glm::normalize(q);
  return FromGlm(n.w < 0 ? -n : n);
}

bool IsFinite(const dmat4& m) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      if (!std::isfinite(m[c][r])) return false;
    }
  }
  return true;
}

// A transform taken apart: the nearest rotation (polar decomposition), the translation, the length of each
// axis, and whether it mirrors (then the rotation is that of the matrix with its X axis flipped back).
struct Rigid {
  dquat rotation{1, 0, 0, 0};
  dvec3 position{0.0};
  dvec3 scale{1.0};
  bool mirrored = false;
  bool singular = false;
};

Rigid Decompose(const dmat4& m) {
  Rigid out;
  out.position = dvec3(m[3]);
  dmat3 a(m);
  const double det = glm::determinant(a);
  if (!(std::abs(det) > 1e-30) || !std::isfinite(det)) {
    out.singular = true;
    return out;
  }
  if (det < 0) {
    out.mirrored = true;
    a[0] = -a[0];
  }
  out.scale = dvec3(glm::length(a[0]), glm::length(a[1]), glm::length(a[2]));
  // Newton's iteration for the polar factor, started from the matrix scaled to determinant 1: one step for
  // a uniform scale, a few for anything else.
  dmat3 q = a / std::cbrt(std::abs(det));
  for (int i = 0; i < 64; ++i) {
    const dmat3 next = 0.5 * (q + glm::transpose(glm::inverse(q)));
    double change = 0;
    for (int c = 0; c < 3; ++c) change = std::max(change, glm::length(next[c] - q[c]));
    q = next;
    if (change < 1e-15) break;
  }
  out.rotation = glm::normalize(glm::quat_cast(q));
  return out;
}

bool Uniform(const dvec3& s) {
  const double lo = std::min({s.x, s.y, s.z}), hi = std::max({s.x, s.y, s.z});
  return hi - lo <= kScaleTolerance * hi;
}

double Mean(const dvec3& s) { return (s.x + s.y + s.z) / 3.0; }

// --- Metadata -----------------------------------------------------------------------------------------

// assimp keeps GlobalSettings' doubles as floats; the file wrote a decimal (2.54 for inches), which is the
// shortest one that rounds to that float.
double ShortestDecimal(float value) {
  char text[32];
  for (int digits = 1; digits <= 9; ++digits) {
    std::snprintf(text, sizeof text, "%.*g", digits, static_cast<double>(value));
    const double d = std::strtod(text, nullptr);
    if (static_cast<float>(d) == value) return d;
  }
  return value;
}

bool MetaNumber(const aiScene& scene, const char* key, double& value) {
  const aiMetadata* meta = scene.mMetaData;
  if (meta == nullptr) return false;
  for (unsigned i = 0; i < meta->mNumProperties; ++i) {
    if (std::string_view(meta->mKeys[i].C_Str()) != key) continue;
    const aiMetadataEntry& e = meta->mValues[i];
    if (e.mData == nullptr) return false;
    switch (e.mType) {
      case AI_INT32: value = *static_cast<const int32_t*>(e.mData); return true;
      case AI_UINT64: value = static_cast<double>(*static_cast<const uint64_t*>(e.mData)); return true;
      case AI_FLOAT: value = ShortestDecimal(*static_cast<const float*>(e.mData)); return true;
      case AI_DOUBLE: value = *static_cast<const double*>(e.mData); return true;
      default: return false;
    }
  }
  return false;
}

// FBX GlobalSettings: each of UpAxis, FrontAxis and CoordAxis is 0, 1 or 2 (x, y, z) with a sign of 1 or
// -1. Up is up, front is the way the character faces (Maya's +Z, Blender's and Max's -Y), and the frame is
// right-handed when coord x up = front.
AxisConvention ReadAxes(const aiScene& scene, const std::string& where, std::vector<std::string>& warnings) {
  AxisConvention axes = kBvhAxes;
  auto read_axis = [&](const char* axis_key, const char* sign_key, int fallback_axis, dvec3& out) {
    double axis = fallback_axis, sign = 1;
    MetaNumber(scene, axis_key, axis);
    MetaNumber(scene, sign_key, sign);
    if (!(axis == 0 || axis == 1 || axis == 2) || !(sign == 1 || sign == -1)) {
      warnings.push_back(where + ": GlobalSettings " + axis_key + " " + Number(axis) + ", " + sign_key + " " +
                         Number(sign) + " is not an axis; taking the FBX default");
      axis = fallback_axis;
      sign = 1;
    }
    out = dvec3(0.0);
    out[static_cast<int>(axis)] = sign;
  };
  dvec3 up, front, coord;
  read_axis("UpAxis", "UpAxisSign", 1, up);
  read_axis("FrontAxis", "FrontAxisSign", 2, front);
  read_axis("CoordAxis", "CoordAxisSign", 0, coord);
  const double handed = glm::dot(glm::cross(coord, up), front);
  if (std::abs(handed) != 1.0) {
    warnings.push_back(where + ": GlobalSettings names the same axis twice (up, front, coord); taking Y up, +Z front, "
                                "right-handed");
    up = dvec3(0, 1, 0);
    front = dvec3(0, 0, 1);
  }
  auto to_axis = [](const dvec3& v) {
    for (int i = 0; i < 3; ++i) {
      if (v[i] != 0) return static_cast<Axis>(2 * i + (v[i] < 0 ? 1 : 0));
    }
    return Axis::kPosY;
  };
  axes.up = to_axis(up);
  axes.forward = to_axis(front);
  axes.handedness = handed < 0 ? Handedness::kLeft : Handedness::kRight;
  double unit = 1;  // centimetres per unit
  if (MetaNumber(scene, "UnitScaleFactor", unit) && !(unit > 0 && std::isfinite(unit))) {
    warnings.push_back(where + ": GlobalSettings UnitScaleFactor " + Number(unit) +
                       " is not a length; taking centimetres");
    unit = 1;
  }
  axes.units_per_meter = 100.0 / unit;
  return axes;
}

// --- The scene's models -----------------------------------------------------------------------------------

// One part of a model's local transform: an FBX transform component that assimp gave its own helper node
// ("Translation", "PreRotation", "RotationPivot", ...), or the real node's own matrix (kind "").
struct Part {
  std::string kind;
  dmat4 matrix{1.0};
};

bool IsRotationKind(std::string_view kind) {
  return kind == "Rotation" || kind == "PreRotation" || kind == "PostRotation";
}

// One FBX model (node), with the helper nodes assimp put above it folded in.
struct Model {
  std::string name;
  const aiNode* node = nullptr;
  int parent = -1;           // the enclosing model; -1 for assimp's root node
  std::vector<Part> parts;   // outermost first; their product is the model's local transform
  dmat4 local{1.0};
  dmat4 world{1.0};          // node pose
  std::vector<int> children;
};

// The channels one take has for one model.
struct Binding {
  const aiNodeAnim* whole = nullptr;          // a channel named like the model: its whole local transform
  std::vector<const aiNodeAnim*> parts;       // one per Part: a channel for that component, or null
  bool animated() const {
    return whole != nullptr || std::any_of(parts.begin(), parts.end(), [](const aiNodeAnim* c) { return c != nullptr; });
  }
};

// A channel's keys in the sampler's form (key_sampling.h): lerp and slerp between keys, held before the
// first and after the last. An empty track (no times): the channel has no such keys.
struct ChannelKeys {
  KeyTrack position, rotation, scaling;
};

KeyTrack VectorKeys(const aiVectorKey* keys, unsigned count) {
  KeyTrack track;
  track.width = 3;
  track.times.reserve(count);
  track.values.reserve(3 * size_t{count});
  for (unsigned k = 0; k < count; ++k) {
    track.times.push_back(keys[k].mTime);
    track.values.insert(track.values.end(), {keys[k].mValue.x, keys[k].mValue.y, keys[k].mValue.z});
  }
  return track;
}

KeyTrack RotationKeys(const aiQuatKey* keys, unsigned count) {
  KeyTrack track;
  track.width = 4;
  track.times.reserve(count);
  track.values.reserve(4 * size_t{count});
  for (unsigned k = 0; k < count; ++k) {
    const aiQuaternion& q = keys[k].mValue;
    track.times.push_back(keys[k].mTime);
    track.values.insert(track.values.end(), {q.x, q.y, q.z, q.w});
  }
  return track;
}

ChannelKeys KeysOf(const aiNodeAnim& c) {
  return {VectorKeys(c.mPositionKeys, c.mNumPositionKeys), RotationKeys(c.mRotationKeys, c.mNumRotationKeys),
          VectorKeys(c.mScalingKeys, c.mNumScalingKeys)};
}

// The keys one take has for one model: its Binding's channels, converted once for the take.
struct ModelKeys {
  std::optional<ChannelKeys> whole;
  std::vector<std::optional<ChannelKeys>> parts;
};

ModelKeys KeysOf(const Binding& binding) {
  ModelKeys keys;
  if (binding.whole != nullptr) keys.whole = KeysOf(*binding.whole);
  keys.parts.resize(binding.parts.size());
  for (size_t i = 0; i < binding.parts.size(); ++i) {
    if (binding.parts[i] != nullptr) keys.parts[i] = KeysOf(*binding.parts[i]);
  }
  return keys;
}

class SceneReader {
 public:
  SceneReader(const aiScene& scene, std::string where) : scene_(scene), where_(std::move(where)) {}

  Result<CharacterFile> Read(const LoadOptions& options);

 private:
  Status CollectModels();
  Status ChooseJoints();
  Status ComputeRest();
  Result<Skeleton> BuildSkeleton();
  Result<Motion> SampleTake(const aiAnimation& take, const std::string& take_name);

  std::vector<int> ModelsNamed(const std::string& name) const;
  // The model a channel drives and the part it drives (-1: the whole local transform), or {-1, -1}.
  std::pair<int, int> ResolveChannel(const std::string& channel_name, bool prefer_joints) const;
  std::vector<Binding> Bind(const aiAnimation& take, std::vector<std::string>* unresolved) const;
  dmat4 Evaluate(int model, const ModelKeys& keys, double ticks) const;
  std::string Node(int model) const { return where_ + ": node " + Quoted(models_[model].name); }

  const aiScene& scene_;
  std::string where_;
  std::vector<Model> models_;
  std::unordered_map<std::string, std::vector<int>> by_name_;
  std::vector<int> joints_;            // model indices, parents first
  std::vector<int> joint_of_;          // per model: its joint index or -1
  std::vector<bool> is_bone_;          // per model: a mesh skins to it
  std::vector<dmat4> bind_;            // per model: bind-pose world transform (valid for bones)
  std::vector<std::optional<int>> end_site_;  // per joint: the model that is its end site
  std::vector<dmat4> rest_world_;      // per joint: rest world transform (bind pose)
  std::vector<std::string> warnings_;
  AxisConvention axes_;
};

Status SceneReader::CollectModels() {
  // Depth first, parents first, without recursion (a hostile file may nest deeply). Helper nodes pass their
  // component down to the next real node; geometric components apply to the node's mesh only, never to its
  // children or bones, and are left out.
  struct Pending {
    const aiNode* node;
    int parent;
    std::vector<Part> parts;
  };
  std::vector<Pending> stack;
  stack.push_back({scene_.mRootNode, -1, {}});
  while (!stack.empty()) {
    Pending p = std::move(stack.back());
    stack.pop_back();
    const std::string name = p.node->mName.C_Str();
    const dmat4 matrix = FromAssimp(p.node->mTransformation);
    const size_t tag = name.find(kHelperTag);
    if (!IsFinite(matrix)) {
      return MakeError(where_ + ": node " +
                       (tag == std::string::npos ? Quoted(name) + ": its transform"
                                                 : Quoted(name.substr(0, tag)) + ": its " + name.substr(tag + kHelperTag.size())) +
                       " is not finite");
    }
    int parent = p.parent;
    std::vector<Part> below;
    if (tag != std::string::npos) {
      const std::string kind = name.substr(tag + kHelperTag.size());
      below = std::move(p.parts);
      if (kind.rfind("Geometric", 0) != 0) below.push_back({kind, matrix});
    } else {
      Model m;
      m.name = name;
      m.node = p.node;
      m.parent = p.parent;
      m.parts = std::move(p.parts);
      m.parts.push_back({"", matrix});
      for (const Part& part : m.parts) m.local = m.local * part.matrix;
      m.world = p.parent < 0 ? m.local : models_[p.parent].world * m.local;
      parent = static_cast<int>(models_.size());
      if (p.parent >= 0) models_[p.parent].children.push_back(parent);
      by_name_[name].push_back(parent);
      models_.push_back(std::move(m));
    }
    for (unsigned c = p.node->mNumChildren; c-- > 0;) {
      if (p.node->mChildren[c] != nullptr) stack.push_back({p.node->mChildren[c], parent, below});
    }
  }
  return Ok{};
}

std::vector<int> SceneReader::ModelsNamed(const std::string& name) const {
  auto it = by_name_.find(name);
  return it == by_name_.end() ? std::vector<int>{} : it->second;
}

std::pair<int, int> SceneReader::ResolveChannel(const std::string& channel_name, bool prefer_joints) const {
  std::string base = channel_name, kind;
  if (const size_t tag = channel_name.find(kHelperTag); tag != std::string::npos) {
    base = channel_name.substr(0, tag);
    kind = channel_name.substr(tag + kHelperTag.size());
  }
  std::vector<int> candidates = ModelsNamed(base);
  // Names may repeat (Blender writes a mesh object and a bone of the same name); the joint, or the one
  // that carries no mesh, is the one a take animates.
  auto keep = [&](auto predicate) {
    std::vector<int> kept;
    for (int c : candidates) {
      if (predicate(c)) kept.push_back(c);
    }
    if (!kept.empty()) candidates = kept;
  };
  if (candidates.size() > 1 && prefer_joints) keep([&](int c) { return joint_of_[c] >= 0; });
  if (candidates.size() > 1) keep([&](int c) { return models_[c].node->mNumMeshes == 0; });
  if (candidates.size() != 1) return {-1, -1};
  const int model = candidates[0];
  if (kind.empty()) return {model, -1};
  const std::vector<Part>& parts = models_[model].parts;
  for (size_t i = 0; i < parts.size(); ++i) {
    if (parts[i].kind == kind) return {model, static_cast<int>(i)};
  }
  return {-1, -1};
}

std::vector<Binding> SceneReader::Bind(const aiAnimation& take, std::vector<std::string>* unresolved) const {
  std::vector<Binding> bindings(models_.size());
  for (size_t m = 0; m < models_.size(); ++m) bindings[m].parts.assign(models_[m].parts.size(), nullptr);
  for (unsigned c = 0; c < take.mNumChannels; ++c) {
    const aiNodeAnim* channel = take.mChannels[c];
    if (channel == nullptr) continue;
    const auto [model, part] = ResolveChannel(channel->mNodeName.C_Str(), !joint_of_.empty());
    if (model < 0) {
      if (unresolved != nullptr) unresolved->push_back(channel->mNodeName.C_Str());
      continue;
    }
    if (part < 0) bindings[model].whole = channel;
    else bindings[model].parts[part] = channel;
  }
  return bindings;
}

Status SceneReader::ChooseJoints() {
  const size_t n = models_.size();
  is_bone_.assign(n, false);
  bind_.assign(n, dmat4(1.0));
  std::vector<std::string> bind_mismatch;

  // The bones: every node a mesh skins to, with its bind pose. A mesh's bones are in the space of the node
  // that holds the mesh, so a bone's bind world transform is that node's world times the bone's inverse
  // offset matrix (assimp's full world, geometric transform included: the vertices are in that space).
  std::vector<const aiNode*> holder(scene_.mNumMeshes, nullptr);
  for (const Model& m : models_) {
    for (unsigned i = 0; i < m.node->mNumMeshes; ++i) {
      const unsigned mesh = m.node->mMeshes[i];
      if (mesh < holder.size() && holder[mesh] == nullptr) holder[mesh] = m.node;
    }
  }
  for (unsigned mi = 0; mi < scene_.mNumMeshes; ++mi) {
    const aiMesh* mesh = scene_.mMeshes[mi];
    if (mesh == nullptr || mesh->mNumBones == 0) continue;
    dmat4 mesh_world(1.0);
    for (const aiNode* node = holder[mi]; node != nullptr; node = node->mParent) {
      mesh_world = FromAssimp(node->mTransformation) * mesh_world;
    }
    for (unsigned b = 0; b < mesh->mNumBones; ++b) {
      const aiBone* bone = mesh->mBones[b];
      if (bone == nullptr) continue;
      const std::string name = bone->mName.C_Str();
      std::vector<int> candidates;
      for (int c : ModelsNamed(name)) {
        if (models_[c].node->mNumMeshes == 0) candidates.push_back(c);
      }
      if (candidates.empty()) candidates = ModelsNamed(name);
      if (candidates.empty()) {
        return MakeError(where_ + ": mesh " + Quoted(mesh->mName.C_Str()) + " skins to bone " + Quoted(name) +
                         ", which no node is named");
      }
      if (candidates.size() > 1) {
        return MakeError(where_ + ": mesh " + Quoted(mesh->mName.C_Str()) + " skins to bone " + Quoted(name) + ", and " +
                         std::to_string(candidates.size()) + " nodes have that name");
      }
      const int model = candidates[0];
      const dmat4 offset = FromAssimp(bone->mOffsetMatrix);
      if (!IsFinite(offset) || !(std::abs(glm::determinant(offset)) > 1e-30)) {
        return MakeError(where_ + ": bone " + Quoted(name) + ": its offset (inverse bind) matrix in mesh " +
                         Quoted(mesh->mName.C_Str()) + " is " + (IsFinite(offset) ? "singular" : "not finite"));
      }
      const dmat4 bind = mesh_world * glm::inverse(offset);
      if (!IsFinite(bind)) return MakeError(where_ + ": bone " + Quoted(name) + ": its bind pose is not finite");
      if (!is_bone_[model]) {
        is_bone_[model] = true;
        bind_[model] = bind;
      } else {
        const Rigid a = Decompose(bind_[model]), b2 = Decompose(bind);
        if (AngleBetween(a.rotation, b2.rotation) > kPoseAngle ||
            glm::length(a.position - b2.position) > kPoseLength * std::max(1.0, glm::length(a.position))) {
          bind_mismatch.push_back(name);
        }
      }
    }
  }
  if (!bind_mismatch.empty()) {
    warnings_.push_back(where_ + ": meshes are bound to different poses of " + NameList(bind_mismatch) +
                        "; the first mesh's bind pose is used");
  }

  // The set the skeleton must hold: the bones, or with none the animated nodes.
  std::vector<bool> wanted = is_bone_;
  bool any = std::find(wanted.begin(), wanted.end(), true) != wanted.end();
  if (!any) {
    for (unsigned a = 0; a < scene_.mNumAnimations; ++a) {
      if (scene_.mAnimations[a] == nullptr) continue;
      const std::vector<Binding> bindings = Bind(*scene_.mAnimations[a], nullptr);
      for (size_t m = 0; m < n; ++m) {
        if (bindings[m].animated()) wanted[m] = any = true;
      }
    }
    if (!any) {
      return MakeError(where_ + ": no skeleton: no mesh is skinned to bones and no node is animated (" +
                       std::to_string(scene_.mNumMeshes) + " meshes, " + std::to_string(scene_.mNumAnimations) +
                       " takes)");
    }
  }

  // Their common ancestor is the root.
  std::vector<int> depth(n, 0);
  for (size_t m = 1; m < n; ++m) depth[m] = depth[models_[m].parent] + 1;
  int root = -1;
  for (size_t m = 0; m < n; ++m) {
    if (!wanted[m]) continue;
    if (root < 0) {
      root = static_cast<int>(m);
      continue;
    }
    int a = root, b = static_cast<int>(m);
    while (depth[a] > depth[b]) a = models_[a].parent;
    while (depth[b] > depth[a]) b = models_[b].parent;
    while (a != b) a = models_[a].parent, b = models_[b].parent;
    root = a;
  }
  if (root == 0) {
    const bool bones = std::find(is_bone_.begin(), is_bone_.end(), true) != is_bone_.end();
    warnings_.push_back(where_ + ": the " + (bones ? "bones" : "animated nodes") +
                        " have no common ancestor below the scene root, so the scene root " + Quoted(models_[0].name) +
                        " is the root joint");
  }
  std::vector<bool> in(n, false);
  for (size_t m = 0; m < n; ++m) {
    if (!wanted[m]) continue;
    for (int j = static_cast<int>(m); j != root; j = models_[j].parent) in[j] = true;
  }
  in[root] = true;
  joint_of_.assign(n, -1);
  for (size_t m = 0; m < n; ++m) {
    if (!in[m]) continue;
    joint_of_[m] = static_cast<int>(joints_.size());
    joints_.push_back(static_cast<int>(m));
  }

  // Leaf bones Blender (add_leaf_bones) and others add to mark where a bone ends become end sites: the one
  // child of a leaf joint that holds nothing and is named "..._end" or "...End".
  end_site_.assign(joints_.size(), std::nullopt);
  for (size_t j = 0; j < joints_.size(); ++j) {
    const Model& m = models_[joints_[j]];
    std::vector<int> others;
    bool leaf = true;
    for (int c : m.children) {
      if (in[c]) leaf = false;
      else others.push_back(c);
    }
    if (!leaf || others.size() != 1) continue;
    const Model& tip = models_[others[0]];
    std::string lower = tip.name;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char ch) { return std::tolower(ch); });
    if (tip.children.empty() && tip.node->mNumMeshes == 0 && lower.size() >= 3 &&
        lower.compare(lower.size() - 3, 3, "end") == 0) {
      end_site_[j] = others[0];
    }
  }
  return Ok{};
}

Status SceneReader::ComputeRest() {
  // Bones take their bind pose; a joint that is not a bone keeps its node transform relative to its parent
  // joint's rest, and a root that is not a bone its node pose (with everything above it).
  rest_world_.assign(joints_.size(), dmat4(1.0));
  std::vector<std::string> differ, non_uniform, mirrored;
  for (size_t j = 0; j < joints_.size(); ++j) {
    const int m = joints_[j];
    const Model& model = models_[m];
    const int parent = j == 0 ? -1 : joint_of_[model.parent];
    if (is_bone_[m]) rest_world_[j] = bind_[m];
    else rest_world_[j] = parent < 0 ? model.world : rest_world_[parent] * model.local;
    if (!IsFinite(rest_world_[j])) return MakeError(Node(m) + ": its rest transform is not finite");
    const Rigid w = Decompose(rest_world_[j]);
    if (w.singular) return MakeError(Node(m) + ": its rest transform is singular (a zero scale)");
    if (w.mirrored) mirrored.push_back(model.name);
    else if (!Uniform(w.scale)) non_uniform.push_back(model.name);

    // The node pose, for the warning: each bone's transform relative to its parent joint in both poses.
    if (is_bone_[m]) {
      const Rigid bind_local = Decompose(parent < 0 ? rest_world_[j] : glm::inverse(rest_world_[parent]) * rest_world_[j]);
      const Rigid node_local = Decompose(parent < 0 ? model.world : model.local);
      const double length = std::max(1.0, glm::length(bind_local.position));
      if (AngleBetween(bind_local.rotation, node_local.rotation) > kPoseAngle ||
          glm::length(bind_local.position - node_local.position) > kPoseLength * length) {
        differ.push_back(model.name);
      }
    }
  }
  if (!differ.empty()) {
    warnings_.push_back(where_ + ": the node pose differs from the bind pose at " + std::to_string(differ.size()) +
                        (differ.size() == 1 ? " joint (" : " joints (") + NameList(differ) +
                        "); the rest pose is the bind pose, the one the mesh was skinned in");
  }
  if (!non_uniform.empty()) {
    warnings_.push_back(where_ + ": non-uniform scale at " + NameList(non_uniform) +
                        ": the skeleton keeps rotations and offsets, the scale and shear are dropped");
  }
  if (!mirrored.empty()) {
    warnings_.push_back(where_ + ": mirrored (negative scale) at " + NameList(mirrored) +
                        ": a rotation cannot mirror, so the rest rotation is that of the unmirrored frame");
  }
  return Ok{};
}

Result<Skeleton> SceneReader::BuildSkeleton() {
  SkeletonBuilder builder(std::filesystem::path(where_).stem().string());
  builder.SetAxes(axes_);
  std::vector<Rigid> world(joints_.size());
  for (size_t j = 0; j < joints_.size(); ++j) world[j] = Decompose(rest_world_[j]);
  for (size_t j = 0; j < joints_.size(); ++j) {
    const Model& model = models_[joints_[j]];
    Joint joint;
    joint.name = model.name;
    joint.parent = j == 0 ? kNoParent : joint_of_[model.parent];
    // Offsets in world units, so a scale above (Blender's armature object scales by 100) is folded in.
    dquat parent_rotation(1, 0, 0, 0);
    dvec3 parent_position(0.0);
    if (joint.parent != kNoParent) {
      parent_rotation = world[joint.parent].rotation;
      parent_position = world[joint.parent].position;
    }
    const dquat inverse = glm::conjugate(parent_rotation);
    joint.offset = Vec3(inverse * (world[j].position - parent_position));
    joint.rest_rotation = Canonical(inverse * world[j].rotation);
    if (end_site_[j]) {
      const dvec3 tip = dvec3(rest_world_[j] * models_[*end_site_[j]].local[3]);
      joint.end_site = Vec3(glm::conjugate(world[j].rotation) * (tip - world[j].position));
    }
    builder.Add(std::move(joint));
  }
  return builder.Build(where_);
}

dmat4 SceneReader::Evaluate(int model, const ModelKeys& keys, double ticks) const {
  const Model& m = models_[model];
  if (keys.whole) {
    const ChannelKeys& c = *keys.whole;
    const Rigid rest = Decompose(m.local);
    const dvec3 t = c.position.times.empty() ? rest.position : SampleVector(c.position, ticks);
    const dquat r = c.rotation.times.empty() ? rest.rotation : SampleRotation(c.rotation, ticks);
    const dvec3 s = c.scaling.times.empty() ? rest.scale : SampleVector(c.scaling, ticks);
    dmat4 rotation = glm::mat4_cast(r);
    // assimp 5.2 writes one channel for a model whose only extra components are pre and post rotations,
    // with rotation keys Pre * R * Post, while FBX (and assimp's own PostRotation helper node, which
    // holds Post^-1) means Pre * R * Post^-1. Multiplying by the helper's matrix twice makes it so.
    for (const Part& part : m.parts) {
      if (part.kind == "PostRotation") rotation = rotation * part.matrix * part.matrix;
    }
    return glm::translate(dmat4(1.0), t) * rotation * glm::scale(dmat4(1.0), s);
  }
  dmat4 local(1.0);
  for (size_t i = 0; i < m.parts.size(); ++i) {
    const Part& part = m.parts[i];
    const ChannelKeys* c = i < keys.parts.size() && keys.parts[i] ? &*keys.parts[i] : nullptr;
    if (c == nullptr) {
      local = local * part.matrix;
    } else if (IsRotationKind(part.kind) && !c->rotation.times.empty()) {
      local = local * glm::mat4_cast(SampleRotation(c->rotation, ticks));
    } else if (part.kind == "Scaling" && !c->scaling.times.empty()) {
      local = local * glm::scale(dmat4(1.0), SampleVector(c->scaling, ticks));
    } else if (!IsRotationKind(part.kind) && part.kind != "Scaling" && !c->position.times.empty()) {
      local = local * glm::translate(dmat4(1.0), SampleVector(c->position, ticks));
    } else {
      local = local * part.matrix;
    }
  }
  return local;
}

Result<Motion> SceneReader::SampleTake(const aiAnimation& take, const std::string& take_name) {
  const std::string where = where_ + ": take " + Quoted(take_name);
  // The file's frame rate: assimp gives ticks as frames at the FBX TimeMode's rate. TimeMode "default"
  // names none (assimp then counts seconds); FBX's default is 30 frames a second.
  double frame_mode = -1;
  MetaNumber(scene_, "FrameRate", frame_mode);
  double ticks_per_second = take.mTicksPerSecond;
  double fps = ticks_per_second;
  if (!(ticks_per_second > 0) || !std::isfinite(ticks_per_second)) ticks_per_second = 1;
  if (frame_mode == 0 || !(fps >= 1) || !std::isfinite(fps)) {
    fps = 30;
    warnings_.push_back(where + ": the file names no frame rate; sampled at 30 frames a second");
  }
  const double seconds = take.mDuration / ticks_per_second;
  if (!std::isfinite(seconds) || seconds < 0) {
    return MakeError(where + ": its duration " + Number(take.mDuration) + " is not a time");
  }
  const double frames_exact = std::floor(seconds * fps + 1e-6) + 1;
  if (frames_exact > static_cast<double>(kMaxFrames) || frames_exact * static_cast<double>(joints_.size()) > static_cast<double>(kMaxSamples)) {
    return MakeError(where + ": " + Number(frames_exact) + " frames of " + std::to_string(joints_.size()) +
                     " joints is more than this reader takes");
  }
  const size_t frames = static_cast<size_t>(frames_exact);

  std::vector<std::string> unresolved;
  const std::vector<Binding> bindings = Bind(take, &unresolved);
  for (unsigned c = 0; c < take.mNumChannels; ++c) {
    const aiNodeAnim* ch = take.mChannels[c];
    if (ch == nullptr) continue;
    auto finite_keys = [](const auto* keys, unsigned count, auto finite) {
      for (unsigned k = 0; k < count; ++k) {
        if (!std::isfinite(keys[k].mTime) || !finite(keys[k].mValue)) return false;
      }
      return true;
    };
    auto vec_ok = [](const aiVector3D& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); };
    auto quat_ok = [](const aiQuaternion& q) {
      return std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z) && std::isfinite(q.w) &&
             q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w > 1e-12;
    };
    if (!finite_keys(ch->mPositionKeys, ch->mNumPositionKeys, vec_ok) ||
        !finite_keys(ch->mScalingKeys, ch->mNumScalingKeys, vec_ok) ||
        !finite_keys(ch->mRotationKeys, ch->mNumRotationKeys, quat_ok)) {
      return MakeError(where + ": node " + Quoted(ch->mNodeName.C_Str()) + ": a key is not finite");
    }
  }

  std::vector<ModelKeys> keys(models_.size());
  for (size_t m = 0; m < models_.size(); ++m) {
    if (bindings[m].animated()) keys[m] = KeysOf(bindings[m]);
  }

  // Which models move: the joints and what lies above the root (folded into it).
  std::vector<int> above;  // root's ancestors, outermost first
  for (int m = models_[joints_[0]].parent; m >= 0; m = models_[m].parent) above.insert(above.begin(), m);
  const dmat4 above_rest = above.empty() ? dmat4(1.0) : models_[above.back()].world;

  Motion motion;
  motion.frame_time = 1.0 / fps;
  motion.joint_count = joints_.size();
  motion.rotations.resize(frames * joints_.size());
  motion.root_positions.resize(frames);
  std::vector<Rigid> rest(joints_.size());
  std::vector<dmat4> rest_local(joints_.size());  // what a joint without a channel keeps
  for (size_t j = 0; j < joints_.size(); ++j) {
    rest[j] = Decompose(rest_world_[j]);
    rest_local[j] = j == 0 ? glm::inverse(above_rest) * rest_world_[0]
                           : glm::inverse(rest_world_[joint_of_[models_[joints_[j]].parent]]) * rest_world_[j];
  }
  std::vector<dmat4> world(joints_.size());
  std::vector<double> moved(joints_.size(), 0.0);
  std::vector<bool> rescaled(joints_.size(), false), skewed(joints_.size(), false);
  for (size_t f = 0; f < frames; ++f) {
    const double ticks = static_cast<double>(f) / fps * ticks_per_second;
    dmat4 top(1.0);
    for (int m : above) top = top * (bindings[m].animated() ? Evaluate(m, keys[m], ticks) : models_[m].local);
    for (size_t j = 0; j < joints_.size(); ++j) {
      const int m = joints_[j];
      const dmat4 local = bindings[m].animated() ? Evaluate(m, keys[m], ticks) : rest_local[j];
      world[j] = j == 0 ? top * local : world[joint_of_[models_[m].parent]] * local;
      if (!IsFinite(world[j])) return MakeError(where + ": node " + Quoted(models_[m].name) + ": frame " +
                                                std::to_string(f) + " is not finite");
    }
    std::span<Quat> out = motion.Frame(f);
    std::vector<Rigid> parts(joints_.size());
    for (size_t j = 0; j < joints_.size(); ++j) {
      parts[j] = Decompose(world[j]);
      if (parts[j].singular) {
        return MakeError(where + ": node " + Quoted(models_[joints_[j]].name) + ": frame " + std::to_string(f) +
                         " scales it to nothing");
      }
      const int p = j == 0 ? -1 : joint_of_[models_[joints_[j]].parent];
      const dquat parent_rotation = p < 0 ? dquat(1, 0, 0, 0) : parts[p].rotation;
      // w >= 0 on the first frame, then the hemisphere of the frame before, so a clip never flips sign.
      Quat q = Canonical(glm::conjugate(parent_rotation) * parts[j].rotation);
      if (f > 0) {
        const Quat& before = motion.Frame(f - 1)[j];
        if (q.x * before.x + q.y * before.y + q.z * before.z + q.w * before.w < 0) q = Quat{-q.x, -q.y, -q.z, -q.w};
      }
      out[j] = q;
      if (j == 0) {
        motion.root_positions[f] = Vec3(parts[j].position);
        continue;
      }
      const dvec3 offset = glm::conjugate(parent_rotation) * (parts[j].position - parts[p].position);
      const dvec3 rest_offset = glm::conjugate(rest[p].rotation) * (rest[j].position - rest[p].position);
      moved[j] = std::max(moved[j], glm::length(offset - rest_offset) / std::max(1.0, glm::length(rest_offset)));
      const double scale_now = Mean(parts[j].scale) / Mean(parts[p].scale);
      const double scale_rest = Mean(rest[j].scale) / Mean(rest[p].scale);
      if (std::abs(scale_now - scale_rest) > kScaleTolerance * scale_rest) rescaled[j] = true;
      if (!Uniform(parts[j].scale) && Uniform(rest[j].scale)) skewed[j] = true;
    }
  }
  std::vector<std::string> moved_names, scaled_names;
  for (size_t j = 1; j < joints_.size(); ++j) {
    if (moved[j] > kPoseLength) moved_names.push_back(models_[joints_[j]].name);
    if (rescaled[j] || skewed[j]) scaled_names.push_back(models_[joints_[j]].name);
  }
  if (!moved_names.empty()) {
    warnings_.push_back(where + ": moves " + NameList(moved_names) +
                        " away from the rest offset (a translation, or a turn about a pivot); only the root's "
                        "translation is kept");
  }
  if (!scaled_names.empty()) {
    warnings_.push_back(where + ": scales " + NameList(scaled_names) + "; scale is not kept, only rotations");
  }
  if (!unresolved.empty()) {
    warnings_.push_back(where + ": " + std::to_string(unresolved.size()) +
                        " channels animate no single node and are ignored (" + NameList(unresolved) + ")");
  }
  return motion;
}

Result<CharacterFile> SceneReader::Read(const LoadOptions& options) {
  if (scene_.mRootNode == nullptr) return MakeError(where_ + ": the file has no nodes");
  if (Status s = CollectModels(); !s) return s.error();
  axes_ = ReadAxes(scene_, where_, warnings_);
  if (Status s = ChooseJoints(); !s) return s.error();
  if (Status s = ComputeRest(); !s) return s.error();
  Result<Skeleton> skeleton = BuildSkeleton();
  if (!skeleton) return skeleton.error();

  CharacterFile file;
  for (unsigned a = 0; a < scene_.mNumAnimations; ++a) {
    file.clips.push_back(scene_.mAnimations[a] != nullptr ? scene_.mAnimations[a]->mName.C_Str() : "");
  }
  if (options.with_motion) {
    int chosen = -1;
    if (!options.clip.empty()) {
      for (size_t a = 0; a < file.clips.size() && chosen < 0; ++a) {
        if (file.clips[a] == options.clip) chosen = static_cast<int>(a);
      }
      if (chosen < 0) {
        std::string names;
        for (const std::string& c : file.clips) names += (names.empty() ? "" : ", ") + Quoted(c);
        return MakeError(where_ + ": no take named " + Quoted(options.clip) +
                         (file.clips.empty() ? " (the file has no takes)" : " (takes: " + names + ")"));
      }
    } else if (!file.clips.empty()) {
      chosen = 0;
    }
    if (chosen >= 0) {
      if (scene_.mAnimations[chosen] == nullptr) return MakeError(where_ + ": take " + std::to_string(chosen) + " is empty");
      Result<Motion> motion = SampleTake(*scene_.mAnimations[chosen], file.clips[chosen]);
      if (!motion) return motion.error();
      file.motion = std::move(*motion);
    }
  }
  file.skeleton = std::move(*skeleton);
  file.warnings = std::move(warnings_);
  return file;
}

}  // namespace

bool IsFbx(std::string_view bytes) {
  if (bytes.substr(0, kBinaryMagic.size()) == kBinaryMagic) return true;
  // ASCII FBX: comment lines (";"), then the FBXHeaderExtension section. Exporters start with
  // "; FBX 7.4.0 project file"; some write no comment at all.
  std::string_view text = SkipBomAndSpace(bytes.substr(0, 64 * 1024));
  if (text.substr(0, 5) == "; FBX") return true;
  while (!text.empty() && text[0] == ';') {
    const size_t end = text.find('\n');
    text = end == std::string_view::npos ? std::string_view() : SkipBomAndSpace(text.substr(end + 1));
  }
  return text.substr(0, 18) == "FBXHeaderExtension";
}

Result<CharacterFile> ParseSceneCharacter(std::string_view bytes, const std::string& where, const LoadOptions& options) {
  if (bytes.empty()) return MakeError(where + ": the file is empty");
  std::string hint = std::filesystem::path(where).extension().string();
  if (!hint.empty() && hint[0] == '.') hint.erase(0, 1);
  std::transform(hint.begin(), hint.end(), hint.begin(), [](unsigned char c) { return std::tolower(c); });
  if (hint.empty() || IsFbx(bytes)) hint = "fbx";

  Assimp::Importer importer;
  // Keep pivots and pre/post rotations as separate "$AssimpFbx$" helper nodes: this reader folds them
  // into their joint itself (docs/formats.md says why), and so knows each component.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS, true);
  // A skeleton needs no textures, cameras or lights. Takes are read even for a skeleton alone: a file
  // without a skinned mesh has its skeleton in them.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_TEXTURES, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_CAMERAS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_LIGHTS, false);
  // Bones without weights still say where the skeleton is.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_REMOVE_EMPTY_BONES, false);
  const aiScene* scene = nullptr;
  std::string reason;
  try {
    scene = importer.ReadFileFromMemory(bytes.data(), bytes.size(), 0, hint.c_str());
  } catch (const std::exception& e) {  // assimp catches its own; this is for anything that gets past it
    reason = e.what();
  }
  if (scene == nullptr) {
    if (reason.empty()) reason = importer.GetErrorString();
    if (reason.empty()) reason = "unknown error";
    return MakeError(where + ": assimp cannot read it as FBX: " + reason);
  }
  SceneReader reader(*scene, where);
  return reader.Read(options);
}

}  // namespace animera

// Debian's assimp 5.2 is built with its assertions on, and a failed one calls std::abort(): a broken file
// (a cut or corrupted FBX) would end the program. This definition takes the place of assimp's own (the
// executable's symbol wins over the shared library's; assimp 5.2 has no setAiAssertHandler to call), and
// turns the failure into an exception, which assimp's importer catches and reports as the file's error
// ("assimp cannot read it as FBX: assimp's check ... failed"). tests/fbx_test.cc feeds it such files.
namespace Assimp {
void aiAssertViolation(const char* expression, const char* file, int line);
void aiAssertViolation(const char* expression, const char* file, int line) {
  throw std::runtime_error(std::string("assimp's check '") + expression + "' failed (" + file + ":" +
                           std::to_string(line) + ")");
}
}  // namespace Assimp
