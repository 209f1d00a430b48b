// SPDX-License-Identifier: MIT
#include "protocols/axis/channels.h"

#include <cmath>

namespace animera::axis {
namespace {

constexpr float kRadiansPerDegree = 3.14159265358979323846f / 180.0f;

// A rotation about one coordinate axis (0 = X, 1 = Y, 2 = Z).
Quat AboutAxis(int axis, float degrees) {
  const float half = 0.5f * degrees * kRadiansPerDegree;
  Quat q{0.0f, 0.0f, 0.0f, std::cos(half)};
  (axis == 0 ? q.x : axis == 1 ? q.y : q.z) = std::sin(half);
  return q;
}

}  // namespace

size_t ChannelCount(size_t bones, ChannelLayout layout) {
  return (layout.reference ? 6 : 0) + (layout.displacement ? 6 * bones : 3 + 3 * bones);
}

bool LayoutOfCount(size_t bones, size_t count, ChannelLayout& layout) {
  for (const bool displacement : {false, true}) {
    for (const bool reference : {false, true}) {
      if (ChannelCount(bones, {displacement, reference}) == count) {
        layout = {displacement, reference};
        return true;
      }
    }
  }
  return false;
}

Quat FromDegrees(EulerOrder order, float a0, float a1, float a2) {
  return AboutAxis(order.axes[0], a0) * AboutAxis(order.axes[1], a1) * AboutAxis(order.axes[2], a2);
}

DropReason ReadPose(std::span<const float> values, ChannelLayout layout, EulerOrder order, std::span<Quat> rotations,
                    Vec3& root_position) {
  for (float v : values) {
    if (!std::isfinite(v)) return DropReason::kNonFinite;
  }
  size_t at = 0;
  Quat reference = kIdentityQuat;
  Vec3 reference_position(0.0f);
  if (layout.reference) {
    reference_position = Vec3(values[0], values[1], values[2]);
    reference = FromDegrees(order, values[3], values[4], values[5]);
    at = 6;
  }
  const Vec3 hips(values[at], values[at + 1], values[at + 2]);
  if (!layout.displacement) at += 3;
  for (size_t j = 0; j < rotations.size(); ++j) {
    if (layout.displacement) at += 3;  // the bone's own position, not used
    rotations[j] = FromDegrees(order, values[at], values[at + 1], values[at + 2]);
    at += 3;
  }
  root_position = hips;
  if (layout.reference) {
    // The reference bone is the Hips' parent.
    rotations[0] = reference * rotations[0];
    root_position = reference_position + Rotate(reference, hips);
  }
  return DropReason::kNone;
}

}  // namespace animera::axis
