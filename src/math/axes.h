// SPDX-License-Identifier: MIT
//
// How a skeleton's coordinates are meant: which axis is up, which way the character faces in its rest
// pose, the handedness of the frame and the length unit. Two conventions define one conversion matrix.
#pragma once

#include <string>
#include <string_view>

#include <glm/mat3x3.hpp>

#include "base/result.h"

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

}  // namespace animera
