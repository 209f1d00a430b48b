// SPDX-License-Identifier: MIT
#include "math/axes.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

namespace animera {
namespace {

struct NamedConvention {
  std::string_view name;
  AxisConvention axes;
};

constexpr NamedConvention kNamed[] = {
    {"bvh", kBvhAxes},
    {"maya", kBvhAxes},
    {"motionbuilder", kBvhAxes},
    {"unity", {Axis::kPosY, Axis::kPosZ, Handedness::kLeft, 1.0}},
    {"unreal", {Axis::kPosZ, Axis::kPosX, Handedness::kLeft, 100.0}},
    {"blender", {Axis::kPosZ, Axis::kNegY, Handedness::kRight, 1.0}},
};

std::vector<std::string_view> Split(std::string_view text, char separator) {
  std::vector<std::string_view> parts;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t end = std::min(text.find(separator, start), text.size());
    std::string_view part = text.substr(start, end - start);
    while (!part.empty() && part.front() == ' ') part.remove_prefix(1);
    while (!part.empty() && part.back() == ' ') part.remove_suffix(1);
    if (!part.empty()) parts.push_back(part);
    start = end + 1;
  }
  return parts;
}

bool ParseAxis(std::string_view text, Axis& axis) {
  bool negative = false;
  if (!text.empty() && (text.front() == '+' || text.front() == '-')) {
    negative = text.front() == '-';
    text.remove_prefix(1);
  }
  if (text.size() != 1) return false;
  switch (text[0]) {
    case 'x': case 'X': axis = negative ? Axis::kNegX : Axis::kPosX; return true;
    case 'y': case 'Y': axis = negative ? Axis::kNegY : Axis::kPosY; return true;
    case 'z': case 'Z': axis = negative ? Axis::kNegZ : Axis::kPosZ; return true;
    default: return false;
  }
}

bool ParseUnit(std::string_view text, double& units_per_meter) {
  if (text == "m") units_per_meter = 1.0;
  else if (text == "cm") units_per_meter = 100.0;
  else if (text == "mm") units_per_meter = 1000.0;
  else if (text == "in" || text == "inch") units_per_meter = 1.0 / 0.0254;
  else if (text == "ft") units_per_meter = 1.0 / 0.3048;
  else {
    const std::string copy(text);
    char* end = nullptr;
    const double value = std::strtod(copy.c_str(), &end);
    if (end != copy.c_str() + copy.size() || !(value > 0) || !std::isfinite(value)) return false;
    units_per_meter = value;
  }
  return true;
}

std::string_view AxisName(Axis axis) {
  constexpr std::string_view kNames[] = {"+x", "-x", "+y", "-y", "+z", "-z"};
  return kNames[static_cast<int>(axis)];
}

// The character's right side: forward x up in a right-handed frame, up x forward in a left-handed one,
// because the same arithmetic cross product means the opposite side when the frame is mirrored.
glm::dvec3 RightVector(const AxisConvention& axes) {
  const glm::dvec3 up = AxisVector(axes.up), forward = AxisVector(axes.forward);
  return axes.handedness == Handedness::kRight ? glm::cross(forward, up) : glm::cross(up, forward);
}

}  // namespace

glm::dvec3 AxisVector(Axis axis) {
  const double sign = (static_cast<int>(axis) % 2 == 0) ? 1.0 : -1.0;
  glm::dvec3 v(0.0);
  v[static_cast<int>(axis) / 2] = sign;
  return v;
}

Result<AxisConvention> ParseAxisConvention(std::string_view text) {
  AxisConvention axes = kBvhAxes;
  const std::vector<std::string_view> parts = Split(text, ',');
  if (parts.empty()) return MakeError("empty axis convention");
  for (size_t i = 0; i < parts.size(); ++i) {
    const std::string_view part = parts[i];
    const size_t eq = part.find('=');
    if (eq == std::string_view::npos) {
      bool found = false;
      for (const NamedConvention& named : kNamed) {
        if (named.name == part) axes = named.axes, found = true;
      }
      if (!found || i != 0) {
        return MakeError("unknown axis convention '" + std::string(part) +
                         "' (names: bvh, maya, motionbuilder, unity, unreal, blender; or up=,forward=,hand=,unit=)");
      }
      continue;
    }
    const std::string_view key = part.substr(0, eq), value = part.substr(eq + 1);
    bool good = false;
    if (key == "up") good = ParseAxis(value, axes.up);
    else if (key == "forward") good = ParseAxis(value, axes.forward);
    else if (key == "hand" || key == "handedness") {
      good = value == "right" || value == "left";
      axes.handedness = value == "left" ? Handedness::kLeft : Handedness::kRight;
    } else if (key == "unit" || key == "units") good = ParseUnit(value, axes.units_per_meter);
    if (!good) return MakeError("bad axis setting '" + std::string(part) + "'");
  }
  if (static_cast<int>(axes.up) / 2 == static_cast<int>(axes.forward) / 2) {
    return MakeError("axis convention '" + std::string(text) + "': up and forward must be different axes");
  }
  return axes;
}

std::string ToString(const AxisConvention& axes) {
  char unit[32];
  std::snprintf(unit, sizeof unit, "%g", axes.units_per_meter);
  return "up=" + std::string(AxisName(axes.up)) + ",forward=" + std::string(AxisName(axes.forward)) +
         ",hand=" + (axes.handedness == Handedness::kRight ? "right" : "left") + ",unit=" +
         (axes.units_per_meter == 100.0 ? std::string("cm")
          : axes.units_per_meter == 1.0 ? std::string("m")
                                        : std::string(unit));
}

glm::dmat3 ConversionMatrix(const AxisConvention& source, const AxisConvention& target) {
  // Columns are the up, forward and right directions; M * S = T gives M = T * S^-1 = T * S^T.
  const glm::dmat3 s(AxisVector(source.up), AxisVector(source.forward), RightVector(source));
  const glm::dmat3 t(AxisVector(target.up), AxisVector(target.forward), RightVector(target));
  const double scale = target.units_per_meter / source.units_per_meter;
  return scale * t * glm::transpose(s);
}

AxisChange AxisChange::Between(const AxisConvention& from, const AxisConvention& to) {
  AxisChange c;
  if (from == to) return c;
  const glm::dmat3 m = ConversionMatrix(from, to);
  c.scale = static_cast<float>(to.units_per_meter / from.units_per_meter);
  c.orthogonal = glm::mat3(m / (to.units_per_meter / from.units_per_meter));
  c.determinant = glm::determinant(m) < 0 ? -1.0f : 1.0f;
  c.identity = false;
  return c;
}

Quat AxisChange::Rotation(const Quat& q) const {
  if (identity) return q;
  const Vec3 axis = determinant * (orthogonal * Vec3(q.x, q.y, q.z));
  return Quat{axis.x, axis.y, axis.z, q.w};
}

}  // namespace animera
