// SPDX-License-Identifier: MIT
#include "math/swing.h"

namespace animera {
namespace {

template <typename T>
glm::qua<T> Swing(glm::vec<3, T> from, glm::vec<3, T> to, T opposite) {
  from = glm::normalize(from);
  to = glm::normalize(to);
  const T d = glm::dot(from, to);
  if (d < T(-1) + opposite) {
    glm::vec<3, T> axis = glm::cross(from, glm::vec<3, T>(1, 0, 0));
    if (glm::dot(axis, axis) < T(1e-6)) axis = glm::cross(from, glm::vec<3, T>(0, 1, 0));
    axis = glm::normalize(axis);
    return glm::qua<T>(T(0), axis.x, axis.y, axis.z);
  }
  const glm::vec<3, T> c = glm::cross(from, to);
  return glm::normalize(glm::qua<T>(T(1) + d, c.x, c.y, c.z));
}

}  // namespace

glm::dquat SwingBetween(glm::dvec3 from, glm::dvec3 to) { return Swing(from, to, 1e-12); }
glm::quat SwingBetween(glm::vec3 from, glm::vec3 to) { return Swing(from, to, 1e-6f); }

}  // namespace animera
