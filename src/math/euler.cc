// SPDX-License-Identifier: MIT
#include "math/euler.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_access.hpp>
#include <glm/mat3x3.hpp>

namespace animera {

std::optional<EulerOrder> ParseEulerOrder(std::string_view text) {
  if (text.size() != 3) return std::nullopt;
  EulerOrder order;
  for (int i = 0; i < 3; ++i) {
    const char c = static_cast<char>(text[i] | 0x20);
    if (c < 'x' || c > 'z') return std::nullopt;
    order.axes[i] = c - 'x';
  }
  if (order.axes[0] == order.axes[1] || order.axes[1] == order.axes[2] || order.axes[0] == order.axes[2]) {
    return std::nullopt;
  }
  return order;
}

std::string ToString(EulerOrder order) {
  std::string s;
  for (int a : order.axes) s += static_cast<char>('X' + a);
  return s;
}

glm::dquat QuatFromEuler(EulerOrder order, const std::array<double, 3>& radians) {
  glm::dquat q(1, 0, 0, 0);
  for (int i = 0; i < 3; ++i) {
    glm::dvec3 axis(0.0);
    axis[order.axes[i]] = 1.0;
    q = q * glm::angleAxis(radians[i], axis);
  }
  return q;
}

std::array<double, 3> EulerFromQuat(EulerOrder order, const glm::dquat& rotation) {
  const glm::dmat3 m = glm::mat3_cast(glm::normalize(rotation));
  auto at = [&](int row, int column) { return m[column][row]; };  // GLM stores columns
  const int i = order.axes[0], j = order.axes[1], k = order.axes[2];
  // Parity of the permutation (i, j, k): +1 for XYZ, YZX, ZXY; -1 for the others.
  const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  const double sin_b = std::clamp(s * at(i, k), -1.0, 1.0);
  std::array<double, 3> angles{};
  angles[1] = std::asin(sin_b);
  if (std::abs(sin_b) < 1.0 - 1e-12) {
    angles[0] = std::atan2(-s * at(j, k), at(k, k));
    angles[2] = std::atan2(-s * at(i, j), at(i, i));
  } else {
    // Gimbal lock: only a + c (or a - c) is defined; put it all in the first angle.
    angles[0] = std::atan2(s * at(k, j), at(j, j));
    angles[2] = 0.0;
  }
  return angles;
}

}  // namespace animera
