// SPDX-License-Identifier: MIT
//
// glTF nodes: each node's local transform (matrix or TRS) checked and taken apart, and the node tree
// checked to be a forest.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "base/result.h"
#include "io/gltf_context.h"

namespace animera::gltf {

struct Trs {
  glm::dvec3 t{0.0};
  glm::dquat r{1.0, 0.0, 0.0, 0.0};
  glm::dvec3 s{1.0};
};

glm::dmat4 ToMatrix(const Trs& x);

// The rotation nearest to `a` (its polar factor).
glm::dmat3 NearestRotation(const glm::dmat3& a);

struct Decomposed {
  Trs trs;               // translation, the nearest rotation, and the columns' lengths as the scale
  bool sheared = false;  // the 3x3 part is not a rotation times a scale along the local axes
};

// Splits an affine matrix, or says in `why` why it cannot: not finite, not affine, singular, or
// mirroring (a joint can only rotate, and a mirror is no rotation).
std::optional<Decomposed> Decompose(const glm::dmat4& m, std::string* why);

// Node `index`'s local transform, from its matrix or its TRS, checked (sizes, finite, a unit rotation,
// a positive scale); a sheared matrix is warned about and its nearest rotation kept.
Result<Trs> NodeTransform(const Context& c, int index);

// Each node's parent (-1 for a top node), checked to be a forest: children in range, one parent each,
// no cycles.
Result<std::vector<int>> NodeParents(const Context& c);

}  // namespace animera::gltf
