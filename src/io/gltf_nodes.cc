// SPDX-License-Identifier: MIT
// glTF node transforms taken apart and the node tree checked (gltf_nodes.h).
#include "io/gltf_nodes.h"

#include <algorithm>
#include <cmath>

#include <glm/matrix.hpp>

namespace animera::gltf {
namespace {

using glm::dmat3;
using glm::dmat4;
using glm::dquat;
using glm::dvec3;
using glm::dvec4;

bool Finite(const dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

}  // namespace

dmat4 ToMatrix(const Trs& x) {
  dmat4 m = glm::mat4_cast(x.r);
  m[0] *= x.s.x;
  m[1] *= x.s.y;
  m[2] *= x.s.z;
  m[3] = dvec4(x.t, 1.0);
  return m;
}

// Normalising the columns removes a scale along the local axes exactly (a TRS node), and Newton's
// iteration Q <- (Q + Q^-T) / 2 removes any shear left.
dmat3 NearestRotation(const dmat3& a) {
  dmat3 q(glm::normalize(a[0]), glm::normalize(a[1]), glm::normalize(a[2]));
  for (int i = 0; i < 60; ++i) {
    const dmat3 next = 0.5 * (q + glm::transpose(glm::inverse(q)));
    double change = 0;
    for (int col = 0; col < 3; ++col) change = std::max(change, glm::length(next[col] - q[col]));
    q = next;
    if (change < 1e-15) break;
  }
  return q;
}

std::optional<Decomposed> Decompose(const dmat4& m, std::string* why) {
  for (int col = 0; col < 4; ++col) {
    if (!Finite(dvec3(m[col])) || !std::isfinite(m[col][3])) {
      *why = "is not finite (NaN or infinite)";
      return std::nullopt;
    }
  }
  if (std::abs(m[0][3]) > 1e-6 || std::abs(m[1][3]) > 1e-6 || std::abs(m[2][3]) > 1e-6 ||
      std::abs(m[3][3] - 1.0) > 1e-6) {
    *why = Cat("is not an affine transform (its last row is ", Num(m[0][3]), " ", Num(m[1][3]), " ", Num(m[2][3]), " ",
               Num(m[3][3]), ", not 0 0 0 1)");
    return std::nullopt;
  }
  const dmat3 a(m);
  const dvec3 scale(glm::length(a[0]), glm::length(a[1]), glm::length(a[2]));
  const double det = glm::determinant(a);
  const double largest = std::max({scale.x, scale.y, scale.z});
  if (!(largest > 0) || !(std::abs(det) > 1e-9 * largest * largest * largest) ||
      !(std::min({scale.x, scale.y, scale.z}) > 0)) {
    *why = Cat("is singular (determinant ", Num(det), "): it flattens space, so no rotation can be read from it");
    return std::nullopt;
  }
  if (det < 0) {
    *why = "mirrors (its determinant is negative): a joint can only rotate";
    return std::nullopt;
  }
  Decomposed d;
  const dmat3 q = NearestRotation(a);
  d.trs.t = dvec3(m[3]);
  d.trs.r = glm::normalize(glm::quat_cast(q));
  d.trs.s = scale;
  const dvec3 x = a[0] / scale.x, y = a[1] / scale.y, z = a[2] / scale.z;
  d.sheared = std::abs(glm::dot(x, y)) > 1e-4 || std::abs(glm::dot(y, z)) > 1e-4 || std::abs(glm::dot(x, z)) > 1e-4;
  return d;
}

Result<Trs> NodeTransform(const Context& c, int index) {
  const tinygltf::Node& node = c.model.nodes[index];
  const std::string label = c.NodeLabel(index);
  const auto all_finite = [](const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
  };
  if (!node.matrix.empty()) {
    if (node.matrix.size() != 16)
      return c.Fail(Cat(label, ": matrix is a list of ", Str(node.matrix.size()), " numbers, not 16"));
    if (!all_finite(node.matrix)) return c.Fail(Cat(label, ": matrix is not finite (NaN or infinite)"));
    dmat4 m;
    for (int col = 0; col < 4; ++col) {
      for (int row = 0; row < 4; ++row) m[col][row] = node.matrix[static_cast<size_t>(col * 4 + row)];
    }
    std::string why;
    const std::optional<Decomposed> d = Decompose(m, &why);
    if (!d) return c.Fail(Cat(label, ": matrix ", why));
    if (d->sheared) c.Warn(Cat(label, ": matrix shears; the shear is dropped (the nearest rotation is kept)"));
    return d->trs;
  }
  const auto check = [&](const std::vector<double>& v, size_t size, const char* name) -> std::optional<Error> {
    if (!v.empty() && v.size() != size) {
      return c.Fail(Cat(label, ": ", name, " is a list of ", Str(v.size()), " numbers, not ", Str(size)));
    }
    if (!all_finite(v)) return c.Fail(Cat(label, ": ", name, " is not finite (NaN or infinite)"));
    return std::nullopt;
  };
  if (auto e = check(node.translation, 3, "translation")) return *e;
  if (auto e = check(node.rotation, 4, "rotation")) return *e;
  if (auto e = check(node.scale, 3, "scale")) return *e;
  Trs x;
  if (!node.translation.empty()) x.t = dvec3(node.translation[0], node.translation[1], node.translation[2]);
  if (!node.rotation.empty()) {
    // glTF stores x, y, z, w; glm::dquat takes w first.
    const dquat q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
    const double norm = glm::length(q);
    if (!(norm > 1e-6))
      return c.Fail(Cat(label, ": rotation (", Num(q.x), " ", Num(q.y), " ", Num(q.z), " ", Num(q.w),
                        ") is not a unit quaternion"));
    x.r = q / norm;
  }
  if (!node.scale.empty()) {
    x.s = dvec3(node.scale[0], node.scale[1], node.scale[2]);
    if (!(x.s.x > 0 && x.s.y > 0 && x.s.z > 0)) {
      return c.Fail(Cat(label, ": scale (", Num(x.s.x), " ", Num(x.s.y), " ", Num(x.s.z),
                        ") is zero or negative (a mirror) somewhere; a joint can only rotate"));
    }
  }
  return x;
}

Result<std::vector<int>> NodeParents(const Context& c) {
  const int n = static_cast<int>(c.model.nodes.size());
  std::vector<int> parent(static_cast<size_t>(n), -1);
  for (int i = 0; i < n; ++i) {
    for (const int child : c.model.nodes[i].children) {
      if (child < 0 || child >= n) {
        return c.Fail(
            Cat(c.NodeLabel(i), ": child ", Str(child), " is out of range (the file has ", Str(n), " nodes)"));
      }
      if (child == i) return c.Fail(Cat(c.NodeLabel(i), " lists itself as its own child"));
      if (parent[child] != -1) {
        return c.Fail(Cat(c.NodeLabel(child), " is a child of both ", c.NodeLabel(parent[child]), " and ",
                          c.NodeLabel(i), "; glTF nodes form trees"));
      }
      parent[child] = i;
    }
  }
  // With one parent each, a cycle is a loop of nodes with no top; mark nodes whose top was reached.
  std::vector<char> state(static_cast<size_t>(n), 0);  // 0 unseen, 1 on the current walk, 2 reaches a top
  std::vector<int> walk;
  for (int i = 0; i < n; ++i) {
    walk.clear();
    int j = i;
    while (j != -1 && state[j] == 0) {
      state[j] = 1;
      walk.push_back(j);
      j = parent[j];
    }
    if (j != -1 && state[j] == 1) return c.Fail(Cat(c.NodeLabel(j), " is its own ancestor (a cycle of children)"));
    for (const int k : walk) state[k] = 2;
  }
  return parent;
}

}  // namespace animera::gltf
