// SPDX-License-Identifier: MIT
//
// Animation keys sampled at frame times, for every format whose clips are keys (glTF, FBX): held before
// the first key and after the last, and between two keys stepped, lerped, slerped or on glTF's cubic spline.
#pragma once

#include <cstddef>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

namespace animera {

enum class KeyInterpolation {
  kLinear,  // vectors lerped, rotations slerped (math/slerp.h)
  kStep,    // the value of the last key at or before the time
  kCubic,   // glTF's CUBICSPLINE: a Hermite spline through the values, with each key's in and out tangent
};

// One animated property's keys. `times` ascend, in any unit (seconds, ticks); `values` hold `width`
// numbers an element: 3 for a vector (x y z), 4 for a rotation (x y z w, normalised when sampled).
// kLinear and kStep keep one element a key; kCubic three (in-tangent, value, out-tangent, tangents per
// unit of time), as glTF lays them out.
struct KeyTrack {
  std::vector<double> times;
  std::vector<double> values;
  int width = 3;
  KeyInterpolation interpolation = KeyInterpolation::kLinear;

  // The index of key `key`'s value among the elements (its middle element for kCubic).
  size_t ValueElement(size_t key) const { return interpolation == KeyInterpolation::kCubic ? 3 * key + 1 : key; }
  // Element `element` as a vector (width 3) or a rotation as stored (width 4; glm takes w first).
  glm::dvec3 Vector(size_t element) const {
    return glm::dvec3(values[element * 3 + 0], values[element * 3 + 1], values[element * 3 + 2]);
  }
  glm::dquat Rotation(size_t element) const {
    return glm::dquat(values[element * 4 + 3], values[element * 4 + 0], values[element * 4 + 1], values[element * 4 + 2]);
  }
};

// The track at time `t`: at or before the first key its value, at or after the last key its value, and
// between two keys as `interpolation` says. A track needs at least one key, and `width` 3 for vectors,
// 4 for rotations. Rotations come out unit: keys are normalised before they are slerped, and a cubic
// spline's value is normalised (the key before, where the spline passes through zero).
glm::dvec3 SampleVector(const KeyTrack& track, double t);
glm::dquat SampleRotation(const KeyTrack& track, double t);

}  // namespace animera
