// SPDX-License-Identifier: MIT
// FBX GlobalSettings as assimp keeps them: the skeleton's axes and unit (scene_reader.h).
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>

#include "io/scene_reader.h"

namespace animera::fbx {
namespace {

// assimp keeps GlobalSettings' doubles as floats; the file wrote a decimal (2.54 for inches), which is the
// shortest one that rounds to that float.
double ShortestDecimal(float value) {
  char text[32];
  for (int digits = 1; digits <= 9; ++digits) {
    std::snprintf(text, sizeof text, "%.*g", digits, static_cast<double>(value));
    const double d = std::strtod(text, nullptr);
    if (static_cast<float>(d) == value) return d;
  }
  return value;
}

}  // namespace

bool MetaNumber(const aiScene& scene, const char* key, double& value) {
  const aiMetadata* meta = scene.mMetaData;
  if (meta == nullptr) return false;
  for (unsigned i = 0; i < meta->mNumProperties; ++i) {
    if (std::string_view(meta->mKeys[i].C_Str()) != key) continue;
    const aiMetadataEntry& e = meta->mValues[i];
    if (e.mData == nullptr) return false;
    switch (e.mType) {
      case AI_INT32: value = *static_cast<const int32_t*>(e.mData); return true;
      case AI_UINT64: value = static_cast<double>(*static_cast<const uint64_t*>(e.mData)); return true;
      case AI_FLOAT: value = ShortestDecimal(*static_cast<const float*>(e.mData)); return true;
      case AI_DOUBLE: value = *static_cast<const double*>(e.mData); return true;
      default: return false;
    }
  }
  return false;
}

// Each of UpAxis, FrontAxis and CoordAxis is 0, 1 or 2 (x, y, z) with a sign of 1 or
// -1. Up is up, front is the way the character faces (Maya's +Z, Blender's and Max's -Y), and the frame is
// right-handed when coord x up = front.
AxisConvention ReadAxes(const aiScene& scene, const std::string& where, std::vector<std::string>& warnings) {
  AxisConvention axes = kBvhAxes;
  auto read_axis = [&](const char* axis_key, const char* sign_key, int fallback_axis, dvec3& out) {
    double axis = fallback_axis, sign = 1;
    MetaNumber(scene, axis_key, axis);
    MetaNumber(scene, sign_key, sign);
    if (!(axis == 0 || axis == 1 || axis == 2) || !(sign == 1 || sign == -1)) {
      warnings.push_back(where + ": GlobalSettings " + axis_key + " " + Number(axis) + ", " + sign_key + " " +
                         Number(sign) + " is not an axis; taking the FBX default");
      axis = fallback_axis;
      sign = 1;
    }
    out = dvec3(0.0);
    out[static_cast<int>(axis)] = sign;
  };
  dvec3 up, front, coord;
  read_axis("UpAxis", "UpAxisSign", 1, up);
  read_axis("FrontAxis", "FrontAxisSign", 2, front);
  read_axis("CoordAxis", "CoordAxisSign", 0, coord);
  const double handed = glm::dot(glm::cross(coord, up), front);
  if (std::abs(handed) != 1.0) {
    warnings.push_back(where + ": GlobalSettings names the same axis twice (up, front, coord); taking Y up, +Z front, "
                                "right-handed");
    up = dvec3(0, 1, 0);
    front = dvec3(0, 0, 1);
  }
  auto to_axis = [](const dvec3& v) {
    for (int i = 0; i < 3; ++i) {
      if (v[i] != 0) return static_cast<Axis>(2 * i + (v[i] < 0 ? 1 : 0));
    }
    return Axis::kPosY;
  };
  axes.up = to_axis(up);
  axes.forward = to_axis(front);
  axes.handedness = handed < 0 ? Handedness::kLeft : Handedness::kRight;
  double unit = 1;  // centimetres per unit
  if (MetaNumber(scene, "UnitScaleFactor", unit) && !(unit > 0 && std::isfinite(unit))) {
    warnings.push_back(where + ": GlobalSettings UnitScaleFactor " + Number(unit) +
                       " is not a length; taking centimetres");
    unit = 1;
  }
  axes.units_per_meter = 100.0 / unit;
  return axes;
}

}  // namespace animera::fbx
