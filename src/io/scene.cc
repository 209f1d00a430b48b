// SPDX-License-Identifier: MIT
// FBX characters through assimp: the scene's models, the joints, the bind pose as the rest, the
// skeleton, and the registry's entry points (scene.h); GlobalSettings and takes are rooms of their own.
#include "io/scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <utility>

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>

#include "base/text_reader.h"
#include "io/fbx_budget.h"
#include "io/scene_reader.h"

namespace animera {
namespace fbx {
namespace {

using glm::dmat3;

constexpr std::string_view kBinaryMagic{"Kaydara FBX Binary  \0", 21};
constexpr size_t kMaxNames = 8;  // joints named in one warning

std::string_view SkipBomAndSpace(std::string_view text) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  const size_t start = text.find_first_not_of(" \t\r\n");
  return start == std::string_view::npos ? std::string_view() : text.substr(start);
}

}  // namespace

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

dmat4 FromAssimp(const aiMatrix4x4& m) {
  // assimp stores rows (a1 a2 a3 a4 first, the translation in a4 b4 c4); glm stores columns. Both multiply
  // column vectors.
  dmat4 r(1.0);
  for (int row = 0; row < 4; ++row) {
    for (int col = 0; col < 4; ++col) r[col][row] = m[row][col];
  }
  return r;
}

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
                       (tag == std::string::npos ? QuotedName(name) + ": its transform"
                                                 : QuotedName(name.substr(0, tag)) + ": its " + name.substr(tag + kHelperTag.size())) +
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
        return MakeError(where_ + ": mesh " + QuotedName(mesh->mName.C_Str()) + " skins to bone " + QuotedName(name) +
                         ", which no node is named");
      }
      if (candidates.size() > 1) {
        return MakeError(where_ + ": mesh " + QuotedName(mesh->mName.C_Str()) + " skins to bone " + QuotedName(name) + ", and " +
                         std::to_string(candidates.size()) + " nodes have that name");
      }
      const int model = candidates[0];
      const dmat4 offset = FromAssimp(bone->mOffsetMatrix);
      if (!IsFinite(offset) || !(std::abs(glm::determinant(offset)) > 1e-30)) {
        return MakeError(where_ + ": bone " + QuotedName(name) + ": its offset (inverse bind) matrix in mesh " +
                         QuotedName(mesh->mName.C_Str()) + " is " + (IsFinite(offset) ? "singular" : "not finite"));
      }
      const dmat4 bind = mesh_world * glm::inverse(offset);
      if (!IsFinite(bind)) return MakeError(where_ + ": bone " + QuotedName(name) + ": its bind pose is not finite");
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
                        " have no common ancestor below the scene root, so the scene root " + QuotedName(models_[0].name) +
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
        for (const std::string& c : file.clips) names += (names.empty() ? "" : ", ") + QuotedName(c);
        return MakeError(where_ + ": no take named " + QuotedName(options.clip) +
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

}  // namespace fbx

using fbx::kBinaryMagic;
using fbx::SceneReader;
using fbx::SkipBomAndSpace;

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

  if (Status s = fbx::CheckFbxCost(bytes, options.limits, where); !s) return s.error();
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
