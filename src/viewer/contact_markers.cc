// SPDX-License-Identifier: MIT
#include "viewer/contact_markers.h"

#include <cstdio>

#include <glm/mat3x3.hpp>

#include "viewer/view_model.h"

namespace animera::viewer {
namespace {

void Point(std::string& out, const glm::vec3& p) {
  char s[64];
  std::snprintf(s, sizeof s, "[%.5g,%.5g,%.5g]", p.x, p.y, p.z);
  out += s;
}

constexpr const char* kSides[2] = {"left", "right"};

}  // namespace

FootMarkers DisplayFeet(const engine::ObservedFeet& feet, const AxisConvention& axes) {
  const glm::mat3 to_display = glm::mat3(ConversionMatrix(axes, kDisplayAxes));
  FootMarkers out;
  for (size_t side = 0; side < 2; ++side) {
    const engine::ObservedFoot& f = feet[side];
    out[side] = {f.heel, f.toe, f.weight, to_display * f.heel_lock, to_display * f.toe_lock};
  }
  return out;
}

void ContactSceneField(std::string& out, const engine::ObservedOutput& output) {
  out += ",\"contacts\":";
  if (!output.contacts) {
    out += "null";
    return;
  }
  out += "{\"feet\":[";
  for (size_t side = 0; side < 2; ++side) {
    const engine::ContactTrack::FootJoints& j = output.contacts->joints()[side];
    out += std::string(side ? "," : "") + "{\"side\":\"" + kSides[side] + "\",\"ankle\":" + std::to_string(j.ankle) +
           ",\"toe\":" + std::to_string(j.toe) + "}";
  }
  out += "]}";
}

void ContactFrameField(std::string& out, const FootMarkers* feet) {
  out += ",\"contacts\":";
  if (feet == nullptr) {
    out += "null";
    return;
  }
  out += '[';
  for (size_t side = 0; side < 2; ++side) {
    const FootMarker& f = (*feet)[side];
    char weight[32];
    std::snprintf(weight, sizeof weight, "%.3g", f.weight);
    out += std::string(side ? "," : "") + "{\"side\":\"" + kSides[side] + "\",\"planted\":" + (f.heel || f.toe ? "true" : "false") +
           ",\"heel\":" + (f.heel ? "true" : "false") + ",\"toe\":" + (f.toe ? "true" : "false") + ",\"weight\":" + weight +
           ",\"heel_lock\":";
    Point(out, f.heel_lock);
    out += ",\"toe_lock\":";
    Point(out, f.toe_lock);
    out += '}';
  }
  out += ']';
}

}  // namespace animera::viewer
