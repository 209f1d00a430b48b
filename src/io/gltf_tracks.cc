// SPDX-License-Identifier: MIT
// Which node each joint drives in a file the glTF writer writes into, and its keys' fixed transforms.
#include "io/gltf_tracks.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <optional>
#include <string_view>
#include <unordered_map>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "base/text_reader.h"

namespace animera::gltf {

// Rest poses that agree within this are the same pose (float bind matrices carry about 1e-7).
constexpr double kSamePoseRadians = 1e-3;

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

glm::dquat RotationOf(const glm::dmat4& m) {
  glm::dmat3 r(m);
  for (int c = 0; c < 3; ++c) r[c] = glm::normalize(r[c]);
  if (glm::determinant(r) < 0) r[0] = -r[0];
  return glm::normalize(glm::quat_cast(r));
}

namespace {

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
      warnings.push_back(where + ": joint " + QuotedName(skeleton[j].name) + ": no node of that name is left; the joint is not animated");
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

}  // namespace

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
    names += (names.empty() ? "" : ", ") + QuotedName(label);
  }
  if (!options.skin.empty() && skins.empty()) {
    return MakeError(where + ": no skin named " + QuotedName(options.skin) + " (" +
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
      warnings.push_back(where + ": joint " + QuotedName(skeleton[j].name) + ": its node lies below joint " + QuotedName(skeleton[k].name) +
                         "'s node, which is not its ancestor in the skeleton; the joint is not animated");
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
    warnings.push_back(where + ": joint " + QuotedName(skeleton[worst_joint].name) + ": its rest rotation is " + degrees +
                       " degrees from both its node's and its bind pose (and the worst of the joints): the keys "
                       "assume the skeleton's frames are the nodes' frames (docs/formats.md, glTF output)");
  }
  return plan;
}

}  // namespace animera::gltf
