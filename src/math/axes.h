// SPDX-License-Identifier: MIT
//
// How a skeleton's coordinates are meant: which axis is up, which way the character faces in its rest
// pose, the handedness of the frame and the length unit. Two conventions define one conversion matrix.
#pragma once

#include <string>
#include <string_view>

#include <glm/mat3x3.hpp>

#include "base/result.h"
#include "math/quat.h"

namespace animera {

enum class Axis { kPosX, kNegX, kPosY, kNegY, kPosZ, kNegZ };
enum class Handedness { kRight, kLeft };

struct AxisConvention {
  Axis up = Axis::kPosY;
  Axis forward = Axis::kPosZ;
  Handedness handedness = Handedness::kRight;
  double units_per_meter = 100.0;  // 100: centimetres

  friend bool operator==(const AxisConvention&, const AxisConvention&) = default;
};

// Maya, MotionBuilder and BVH files: Y up, facing +Z, right-handed, centimetres.
inline constexpr AxisConvention kBvhAxes{};
// Unity (and VMC on the wire): Y up, facing +Z, left-handed, metres.
inline constexpr AxisConvention kUnityAxes{Axis::kPosY, Axis::kPosZ, Handedness::kLeft, 1.0};

// Parses a named convention ("bvh", "maya", "unity", "unreal", "blender") or a list of settings,
// e.g. "up=z,forward=x,hand=left,unit=cm". A name may be followed by settings that override it:
// "unity,unit=cm".
Result<AxisConvention> ParseAxisConvention(std::string_view text);
std::string ToString(const AxisConvention& axes);

// The matrix taking source coordinates to target coordinates: it maps the source's up, forward and
// right directions onto the target's and scales by the unit ratio. Its determinant is negative when
// the handedness differs (a mirror).
glm::dmat3 ConversionMatrix(const AxisConvention& source, const AxisConvention& target);

// The unit vector for an axis.
glm::dvec3 AxisVector(Axis axis);

// One conversion applied to local poses: a rotation R becomes M R M^-1 (its axis n goes to
// det(Q) Q n, Q = M with the unit scale divided out, and its angle stays), a position p becomes M p.
// For code that moves poses between conventions one joint at a time (wire adapters); the retarget
// itself folds conversions into its table (docs/math.md).
struct AxisChange {
  glm::mat3 orthogonal{1.0f};  // Q
  float determinant = 1.0f;    // det Q: -1 when the handedness differs
  float scale = 1.0f;          // the unit ratio
  bool identity = true;        // nothing to do

  static AxisChange Between(const AxisConvention& from, const AxisConvention& to);
  Quat Rotation(const Quat& q) const;
  Vec3 Position(const Vec3& p) const { return identity ? p : scale * (orthogonal * p); }
};

}  // namespace animera
