// SPDX-License-Identifier: MIT
//
// Conventions, stated once for the whole project (docs/math.md derives everything from them):
//   - Column vectors: a rotation acts as v' = q v; matrices multiply vectors on the right.
//   - Hamilton quaternions with GLM's product order: (a * b) v = a (b v), i.e. `a * b` applies b first.
//   - Storage order x, y, z, w (the wire format's order). Beware that glm::quat(w, x, y, z) takes w first.
//   - World from local: world_j = world_parent(j) * local_j, products written root first.
//   - Right-handed unless an AxisConvention says otherwise; lengths in the skeleton's own units.
#pragma once

#include <cmath>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

namespace animera {

using Vec3 = glm::vec3;

// A unit rotation quaternion laid out exactly as it travels: x, y, z, w (16 bytes, no padding).
struct Quat {
  float x = 0, y = 0, z = 0, w = 1;

  friend bool operator==(const Quat&, const Quat&) = default;
};
static_assert(sizeof(Quat) == 16 && alignof(Quat) == 4);

inline constexpr Quat kIdentityQuat{};

inline glm::dquat ToGlmD(const Quat& q) { return glm::dquat(q.w, q.x, q.y, q.z); }
inline glm::quat ToGlm(const Quat& q) { return glm::quat(q.w, q.x, q.y, q.z); }
inline Quat FromGlm(const glm::dquat& q) {
  return Quat{static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z),
              static_cast<float>(q.w)};
}
inline Quat FromGlm(const glm::quat& q) { return Quat{q.x, q.y, q.z, q.w}; }

inline float Norm(const Quat& q) { return std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w); }

inline bool IsFinite(const Quat& q) {
  return std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z) && std::isfinite(q.w);
}

// Angle in radians of the rotation taking a to b, sign-agnostic (q and -q are the same rotation).
// Computed as 2*atan2(|vec(a^-1 b)|, |w|) in double: acos of a dot product loses most digits near 0.
inline double AngleBetween(const glm::dquat& a, const glm::dquat& b) {
  const glm::dquat d = glm::conjugate(glm::normalize(a)) * glm::normalize(b);
  const double s = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
  return 2.0 * std::atan2(s, std::abs(d.w));
}
inline double AngleBetween(const Quat& a, const Quat& b) { return AngleBetween(ToGlmD(a), ToGlmD(b)); }

}  // namespace animera

namespace animera {

// Hamilton product in float, GLM's order: (a * b) applies b first.
inline Quat operator*(const Quat& a, const Quat& b) {
  return Quat{a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y, a.w * b.y + a.y * b.w + a.z * b.x - a.x * b.z,
              a.w * b.z + a.z * b.w + a.x * b.y - a.y * b.x, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}

inline Vec3 Rotate(const Quat& q, const Vec3& v) { return ToGlm(q) * v; }

}  // namespace animera
