// SPDX-License-Identifier: MIT
//
// Euler angles as BVH and Maya use them. An order lists three distinct axes; the rotation is the
// product in listed order, R = R_first * R_second * R_third (column vectors), so the last-listed axis
// is applied first. BVH "CHANNELS 3 Zrotation Xrotation Yrotation" is EulerOrder{2, 0, 1}; Maya's
// rotate order "xyz" (x applied first) is the listed order ZYX.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>

#include <glm/gtc/quaternion.hpp>

namespace animera {

struct EulerOrder {
  std::array<int, 3> axes{2, 1, 0};  // 0 = X, 1 = Y, 2 = Z

  friend bool operator==(const EulerOrder&, const EulerOrder&) = default;
};

inline constexpr EulerOrder kEulerZYX{{2, 1, 0}};  // Maya "xyz"; CMU BVH channels
inline constexpr EulerOrder kEulerZXY{{2, 0, 1}};  // most other BVH files

// Parses "ZXY" (case-insensitive); nullopt unless it names three distinct axes.
std::optional<EulerOrder> ParseEulerOrder(std::string_view text);
std::string ToString(EulerOrder order);

// angles[i] is the angle in radians about axis order.axes[i].
glm::dquat QuatFromEuler(EulerOrder order, const std::array<double, 3>& radians);
// The inverse of QuatFromEuler, with the middle angle in [-pi/2, pi/2]. At gimbal lock (middle angle
// +-90 degrees) the last angle is 0.
std::array<double, 3> EulerFromQuat(EulerOrder order, const glm::dquat& rotation);

inline constexpr double kDegreesToRadians = 3.14159265358979323846 / 180.0;

}  // namespace animera
