// SPDX-License-Identifier: MIT
//
// The contact markers in the viewer's messages: which feet of an output with contacts on are planted,
// and where, carried into the display frame (view_model.h), for the page to draw a disc under each.
#pragma once

#include <array>
#include <string>

#include <glm/vec3.hpp>

#include "engine/contact_track.h"
#include "engine/pose_board.h"
#include "math/axes.h"

namespace animera::viewer {

// One foot in the display frame (metres).
struct FootMarker {
  bool heel = false, toe = false;  // the point touches the floor (planted: either)
  float weight = 0;                // how far the foot is blended to its plant, 0 to 1
  glm::vec3 heel_lock{0.0f}, toe_lock{0.0f};  // where each touching point was planted
};
using FootMarkers = std::array<FootMarker, 2>;  // left, right

// `feet` (target world positions in `axes`) in the display frame.
FootMarkers DisplayFeet(const engine::ObservedFeet& feet, const AxisConvention& axes);

// The scene's `contacts` field of a target: null with contacts off, else its feet's joints.
void ContactSceneField(std::string& out, const engine::ObservedOutput& output);
// The frame's `contacts` field of a target: null with contacts off, else each foot's markers.
void ContactFrameField(std::string& out, const FootMarkers* feet);

}  // namespace animera::viewer
