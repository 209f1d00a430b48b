// SPDX-License-Identifier: MIT
// A glTF skin as a skeleton in its bind pose (gltf_skin.h).
#include "io/gltf_skin.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include <glm/matrix.hpp>

#include "io/gltf_accessors.h"

namespace animera::gltf {
namespace {

using glm::dmat4;
using glm::dquat;
using glm::dvec3;

std::vector<std::string> SkinNames(const Context& c) {
  std::vector<std::string> names;
  for (size_t i = 0; i < c.model.skins.size(); ++i) {
    names.push_back(c.model.skins[i].name.empty() ? Cat("skin ", Str(i)) : c.model.skins[i].name);
  }
  return names;
}

// The joints of skin `skin`, parents first, with their paths and unique names.
Result<std::vector<SkinJoint>> CollectJoints(const Context& c, int skin, const std::vector<int>& parent) {
  const tinygltf::Skin& s = c.model.skins[skin];
  const int n = static_cast<int>(c.model.nodes.size());
  if (s.joints.empty()) return c.Fail(Cat(c.SkinLabel(skin), " has no joints"));
  std::vector<int> slot(static_cast<size_t>(n), -1);  // per node: its index in skin.joints
  for (size_t k = 0; k < s.joints.size(); ++k) {
    const int node = s.joints[k];
    if (node < 0 || node >= n) {
      return c.Fail(Cat(c.SkinLabel(skin), ": joint ", Str(k), " is node ", Str(node), ", out of range (the file has ",
                        Str(n), " nodes)"));
    }
    if (slot[node] != -1) return c.Fail(Cat(c.SkinLabel(skin), ": ", c.NodeLabel(node), " is listed twice as a joint"));
    slot[node] = static_cast<int>(k);
  }
  const auto nearest_joint_above = [&](int node) {
    for (int p = parent[node]; p != -1; p = parent[p]) {
      if (slot[p] != -1) return p;
    }
    return -1;
  };
  std::vector<int> roots;
  for (const int node : s.joints) {
    if (nearest_joint_above(node) == -1) roots.push_back(node);
  }
  std::sort(roots.begin(), roots.end());

  // Several roots: one skeleton needs one root. Their lowest common ancestor node is the frame they
  // all move with (glTF requires the skin's `skeleton` node to be it or above it), so it becomes the
  // root joint; if their trees share no node, a root joint at the scene origin holds them.
  std::vector<char> member(static_cast<size_t>(n), 0);
  for (const int node : s.joints) member[node] = 1;
  bool origin_root = false;
  int added_root = -1;
  if (roots.size() > 1) {
    std::vector<int> common;  // the first root's ancestors, top first
    for (int p = parent[roots[0]]; p != -1; p = parent[p]) common.insert(common.begin(), p);
    for (size_t r = 1; r < roots.size(); ++r) {
      std::vector<int> chain;
      for (int p = parent[roots[r]]; p != -1; p = parent[p]) chain.insert(chain.begin(), p);
      size_t shared = 0;
      while (shared < common.size() && shared < chain.size() && common[shared] == chain[shared]) ++shared;
      common.resize(shared);
    }
    std::vector<std::string> root_names;
    for (const int r : roots) root_names.push_back(c.NodeLabel(r));
    if (!common.empty()) {
      added_root = common.back();
      member[added_root] = 1;
      c.Warn(Cat("the joints of ", c.SkinLabel(skin), " have ", Str(roots.size()), " roots (", List(root_names), "); ",
                 c.NodeLabel(added_root), ", their lowest common ancestor, is added as the skeleton's root joint"));
    } else {
      origin_root = true;
      c.Warn(Cat("the joints of ", c.SkinLabel(skin), " have ", Str(roots.size()), " roots (", List(root_names),
                 ") in separate node trees; a root joint 'root' at the scene origin is added above them"));
    }
  }

  std::vector<SkinJoint> joints;
  if (origin_root) joints.push_back(SkinJoint{-1, kNoParent, -1, {}, {}});
  // Depth first over the node forest, children in file order: parents come before their children, and
  // the order is the one a BVH writer keeps.
  std::vector<std::pair<int, int>> stack;  // (node, the skeleton index of its nearest member ancestor)
  for (int top = n - 1; top >= 0; --top) {
    if (parent[top] == -1) stack.emplace_back(top, origin_root ? 0 : kNoParent);
  }
  while (!stack.empty()) {
    const auto [node, above] = stack.back();
    stack.pop_back();
    int here = above;
    if (member[node]) {
      SkinJoint j;
      j.node = node;
      j.parent = above;
      j.skin_slot = slot[node];
      const int stop = above == kNoParent ? -1 : joints[above].node;
      for (int p = node; p != -1 && p != stop; p = parent[p]) j.path.insert(j.path.begin(), p);
      here = static_cast<int>(joints.size());
      joints.push_back(std::move(j));
    }
    const std::vector<int>& children = c.model.nodes[node].children;
    for (auto it = children.rbegin(); it != children.rend(); ++it) stack.emplace_back(*it, here);
  }

  // Names: the node's, "node N" for an unnamed one, made unique.
  std::set<std::string> taken;
  std::vector<std::string> renamed;
  for (SkinJoint& j : joints) {
    std::string name =
        j.node < 0 ? std::string("root")
                   : (c.model.nodes[j.node].name.empty() ? Cat("node ", Str(j.node)) : c.model.nodes[j.node].name);
    if (taken.count(name) != 0) {
      const std::string suffix = j.node < 0 ? std::string("origin") : Str(j.node);
      std::string unique = Cat(name, "_", suffix);
      for (int k = 2; taken.count(unique) != 0; ++k) unique = Cat(name, "_", suffix, "_", Str(k));
      renamed.push_back(Cat(j.node < 0 ? std::string("the added root") : c.NodeLabel(j.node), " -> ", QuotedName(unique)));
      name = unique;
    }
    taken.insert(name);
    j.name = std::move(name);
  }
  if (!renamed.empty()) c.Warn(Cat("joint names made unique: ", List(renamed)));
  return joints;
}

// Rest pose world transforms: each joint's position and rotation, scale removed.
struct World {
  dvec3 position{0.0};
  dquat rotation{1.0, 0.0, 0.0, 0.0};
};

// Reads one skin's rest pose, keeping what the steps share: the node transforms and their world memo.
class SkinReader {
 public:
  SkinReader(const Context& c, const std::vector<int>& parent, std::vector<SkinJoint> joints)
      : c_(c), parent_(parent) {
    skin_.joints = std::move(joints);
  }

  Result<SkinSkeleton> Read(int skin) {
    if (Status s = ReadNodeTransforms(); !s) return s.error();
    if (Status s = BuildRestPose(skin); !s) return s.error();
    CompareWithNodePose();
    return std::move(skin_);
  }

 private:
  Status ReadNodeTransforms();
  Result<dmat4> NodeWorld(int node);
  Status BuildRestPose(int skin);
  void CompareWithNodePose();

  const Context& c_;
  const std::vector<int>& parent_;
  SkinSkeleton skin_;
  std::vector<std::optional<dmat4>> node_world_;  // memo of NodeWorld
  std::vector<World> rest_world_;                 // per skeleton joint
  std::vector<bool> from_bind_;                   // per skeleton joint: rest from its inverse bind matrix
};

Status SkinReader::ReadNodeTransforms() {
  skin_.local.assign(c_.model.nodes.size(), std::nullopt);
  node_world_.assign(c_.model.nodes.size(), std::nullopt);
  for (const SkinJoint& j : skin_.joints) {
    for (const int node : j.path) {
      if (skin_.local[node]) continue;
      Result<Trs> trs = NodeTransform(c_, node);
      if (!trs) return trs.error();
      skin_.local[node] = *trs;
    }
  }
  return Ok{};
}

Result<dmat4> SkinReader::NodeWorld(int node) {
  // Up to the first node whose world transform is known (or the top), then down again: no recursion,
  // however deep the tree.
  std::vector<int> chain;
  for (int n = node; n != -1 && !node_world_[n]; n = parent_[n]) chain.push_back(n);
  for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
    const int n = *it;
    if (!skin_.local[n]) {
      Result<Trs> trs = NodeTransform(c_, n);
      if (!trs) return trs.error();
      skin_.local[n] = *trs;
    }
    const dmat4 local = ToMatrix(*skin_.local[n]);
    node_world_[n] = parent_[n] == -1 ? local : *node_world_[parent_[n]] * local;
  }
  return *node_world_[node];
}

// The rest pose is the bind pose. A skinned vertex v (in the mesh's own coordinates) is drawn at
// sum_j w_j * G_j * IBM_j * v, G_j the joint node's global transform (all its ancestors, skin or
// not) and the skinned mesh node's own transform ignored, as the glTF spec requires. In the pose
// where G_j = IBM_j^-1 every vertex is drawn where the mesh stores it: that is the pose the mesh was
// bound in, and IBM_j^-1 is joint j's global transform in it, in scene coordinates. Joints without
// an inverse bind matrix (the skin has none, or the joint is an added root) take their node pose.
Status SkinReader::BuildRestPose(int skin) {
  const tinygltf::Skin& s = c_.model.skins[skin];
  std::vector<double> ibm;
  if (s.inverseBindMatrices >= 0) {
    Result<std::vector<double>> read = ReadAccessor(
        c_, s.inverseBindMatrices, TINYGLTF_TYPE_MAT4, false, Cat("inverse bind matrices of ", c_.SkinLabel(skin)),
        /*check_finite=*/false);  // checked per joint below, to name the joint
    if (!read) return read.error();
    if (read->size() / 16 < s.joints.size()) {
      return c_.Fail(Cat("accessor ", Str(s.inverseBindMatrices), " (inverse bind matrices of ", c_.SkinLabel(skin),
                         ") holds ", Str(read->size() / 16), " matrices for ", Str(s.joints.size()), " joints"));
    }
    ibm = std::move(*read);
  } else {
    c_.Warn(Cat(c_.SkinLabel(skin), " has no inverseBindMatrices; the rest pose is the nodes' pose"));
  }

  std::vector<dmat4> world_matrix(skin_.joints.size());
  from_bind_.assign(skin_.joints.size(), false);
  for (size_t i = 0; i < skin_.joints.size(); ++i) {
    const SkinJoint& j = skin_.joints[i];
    if (j.node < 0) {
      world_matrix[i] = dmat4(1.0);
    } else if (j.skin_slot >= 0 && !ibm.empty()) {
      dmat4 m;
      for (int col = 0; col < 4; ++col) {
        for (int row = 0; row < 4; ++row)
          m[col][row] = ibm[static_cast<size_t>(j.skin_slot) * 16 + static_cast<size_t>(col * 4 + row)];
      }
      std::string why;
      if (!Decompose(m, &why))
        return c_.Fail(Cat("inverse bind matrix of joint ", QuotedName(j.name), " (", c_.NodeLabel(j.node), ") ", why));
      world_matrix[i] = glm::inverse(m);
      from_bind_[i] = true;
    } else {
      Result<dmat4> w = NodeWorld(j.node);
      if (!w) return w.error();
      world_matrix[i] = *w;
    }
  }

  // Offsets are differences of world positions seen from the parent's (unscaled) frame: a scale
  // anywhere above a joint is thereby folded into the offsets below it, and every joint keeps its
  // world position. Rotations keep only the rotation of each matrix.
  rest_world_.resize(skin_.joints.size());
  skin_.rest.resize(skin_.joints.size());
  std::vector<std::string> uniform, non_uniform;
  for (size_t i = 0; i < skin_.joints.size(); ++i) {
    const SkinJoint& j = skin_.joints[i];
    std::string why;
    const std::optional<Decomposed> d = Decompose(world_matrix[i], &why);
    if (!d) {
      return c_.Fail(Cat("joint ", QuotedName(j.name), " (", c_.NodeLabel(j.node), "): its rest transform ",
                         from_bind_[i] ? "(the inverse of its inverse bind matrix) " : "", why));
    }
    rest_world_[i] = {d->trs.t, d->trs.r};
    const dmat4 local =
        j.parent == kNoParent ? world_matrix[i] : glm::inverse(world_matrix[j.parent]) * world_matrix[i];
    std::string local_why;
    const std::optional<Decomposed> l = Decompose(local, &local_why);
    if (l) {
      const dvec3 sc = l->trs.s;
      const double mean = (sc.x + sc.y + sc.z) / 3.0;
      const bool is_uniform = std::abs(sc.x - mean) < 1e-4 * mean && std::abs(sc.y - mean) < 1e-4 * mean &&
                              std::abs(sc.z - mean) < 1e-4 * mean && !l->sheared;
      if (!is_uniform) {
        non_uniform.push_back(
            Cat(QuotedName(j.name), " (", Num(sc.x), " ", Num(sc.y), " ", Num(sc.z), l->sheared ? ", sheared" : "", ")"));
      } else if (std::abs(mean - 1.0) > 1e-4) {
        uniform.push_back(Cat(QuotedName(j.name), " (", Num(mean), ")"));
      }
    }
  }
  for (size_t i = 0; i < skin_.joints.size(); ++i) {
    const int p = skin_.joints[i].parent;
    Joint& joint = skin_.rest[i];
    joint.name = skin_.joints[i].name;
    joint.parent = p;
    if (p == kNoParent) {
      joint.offset = Vec3(rest_world_[i].position);
      joint.rest_rotation = FromGlm(glm::normalize(rest_world_[i].rotation));
    } else {
      const dquat inverse_parent = glm::conjugate(rest_world_[p].rotation);
      joint.offset = Vec3(inverse_parent * (rest_world_[i].position - rest_world_[p].position));
      joint.rest_rotation = FromGlm(glm::normalize(inverse_parent * rest_world_[i].rotation));
    }
  }
  if (!uniform.empty()) {
    c_.Warn(Cat("uniform scale folded into the offsets below it (joints keep their world positions): ", List(uniform)));
  }
  if (!non_uniform.empty()) {
    c_.Warn(Cat("non-uniform scale dropped (joints keep their world positions and the nearest rotation): ",
                List(non_uniform)));
  }
  return Ok{};
}

// Says which joints the nodes' own transforms place otherwise than the bind pose, and by how much:
// such a file's animations start from the nodes' pose, and a reader that took that pose as the rest
// would retarget from a character that is not the one the mesh was rigged as.
void SkinReader::CompareWithNodePose() {
  std::vector<std::string> differ;
  double worst_position = 0;
  std::string worst_position_joint;
  size_t compared = 0;
  std::vector<dquat> node_world_rotation(skin_.joints.size());
  for (size_t i = 0; i < skin_.joints.size(); ++i) {
    const SkinJoint& j = skin_.joints[i];
    dquat local(1.0, 0.0, 0.0, 0.0);
    for (const int node : j.path) local = local * skin_.local[node]->r;
    node_world_rotation[i] = j.parent == kNoParent ? local : node_world_rotation[j.parent] * local;
    if (!from_bind_[i]) continue;
    Result<dmat4> w = NodeWorld(j.node);
    if (!w) continue;  // every node on the paths was read already; cannot fail here
    ++compared;
    const double local_angle = AngleBetween(local, ToGlmD(skin_.rest[i].rest_rotation));
    const double world_angle = AngleBetween(node_world_rotation[i], rest_world_[i].rotation);
    const double distance = glm::length(dvec3((*w)[3]) - rest_world_[i].position);
    if (distance > worst_position) {
      worst_position = distance;
      worst_position_joint = j.name;
    }
    constexpr double kAngle = 0.1 / 57.29577951308232;
    if (local_angle > kAngle || world_angle > kAngle) {
      differ.push_back(Cat(QuotedName(j.name), " ", Deg(local_angle), " (", Deg(world_angle), " in the world)"));
    }
  }
  if (differ.empty() && worst_position <= 1e-4) return;
  std::string text =
      Cat("the nodes' pose is not the bind pose (inverseBindMatrices); the rest pose is the bind pose, "
          "the one the mesh was rigged in. ");
  if (!differ.empty()) {
    text += Cat(Str(differ.size()), " of ", Str(compared),
                " joints are rotated otherwise, relative to their parents: ", List(differ, 64));
  }
  if (worst_position > 1e-4) {
    text += Cat(differ.empty() ? "" : "; ", "the two poses place joints up to ", Num(worst_position), " apart (",
                QuotedName(worst_position_joint), ")");
  }
  c_.Warn(text);
}

}  // namespace

Result<int> ChooseSkin(const Context& c, const LoadOptions& options, const std::optional<Humanoid>& humanoid) {
  const auto& skins = c.model.skins;
  if (skins.empty()) {
    return c.Fail(Cat(
        "has no skin: a character is the joints of a skin, and this file has none (nodes: ", Str(c.model.nodes.size()),
        ", meshes: ", Str(c.model.meshes.size()), ", animations: ", Str(c.model.animations.size()), ")"));
  }
  const std::vector<std::string> names = SkinNames(c);
  const std::string listing = Cat(Str(skins.size()), " skins: ", List(names, 50));
  if (!options.skin.empty()) {
    for (size_t i = 0; i < names.size(); ++i) {
      if (names[i] == options.skin) return static_cast<int>(i);
    }
    return c.Fail(Cat("has no skin named ", QuotedName(options.skin), " (", listing, ")"));
  }
  if (skins.size() == 1) return 0;
  if (humanoid) {
    if (const int body = BodySkin(c.model, *humanoid); body >= 0) return body;
  }
  return c.Fail(Cat("has several skins and none was chosen; pick one by name (", listing, ")"));
}

Result<SkinSkeleton> ReadSkin(const Context& c, int skin, const std::vector<int>& parent) {
  Result<std::vector<SkinJoint>> joints = CollectJoints(c, skin, parent);
  if (!joints) return joints.error();
  return SkinReader(c, parent, std::move(*joints)).Read(skin);
}

}  // namespace animera::gltf
