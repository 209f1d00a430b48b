// SPDX-License-Identifier: MIT
#include "protocols/xsens/pose.h"

#include <array>
#include <cmath>

#include "protocols/ingress.h"
#include "rig/xsens_skeleton.h"

namespace animera::xsens {
namespace {

constexpr int kNotAJoint = -1;  // a prop's segment
constexpr int kNoSegment = -2;  // an id the layout does not have
constexpr size_t kHead = 6;  // the spine's last segment: Pelvis, L5, L3, T12, T8, Neck, Head

bool Finite(const Vec3& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

// Checks an item's values: kNone, kNonFinite or kNotNormalized.
DropReason Check(const Vec3& p, const Quat& q) {
  if (!Finite(p) || !IsFinite(q)) return DropReason::kNonFinite;
  if (std::abs(Norm(q) - 1.0f) > kNormTolerance) return DropReason::kNotNormalized;
  return DropReason::kNone;
}

Quat Normalized(const Quat& q) {
  const float n = Norm(q);
  return Quat{q.x / n, q.y / n, q.z / n, q.w / n};
}

// The joint of segment `id` in a quaternion sample, kNotAJoint or kNoSegment; ids of segments are 1 to kMaxItems.
int JointOf(int32_t id, const Layout& layout) {
  if (id < 1 || id > static_cast<int32_t>(kMaxItems)) return kNoSegment;
  if (layout.object) return 0;  // an object's one segment, whatever it is numbered
  constexpr int32_t kBody = static_cast<int32_t>(kXsensBodySegments);
  const int32_t props = layout.props;
  const int32_t fingers = layout.fingers ? static_cast<int32_t>(kXsensFingerSegments) : 0;
  if (id <= kBody) return id - 1;
  if (id > kBody && id <= kBody + props) return kNotAJoint;
  if (id > kBody + props && id <= kBody + props + fingers) return id - 1 - props;
  return kNoSegment;
}

}  // namespace

bool HeaderLayout(const Header& h, Layout& layout) {
  if (h.body != kXsensBodySegments || h.props > kXsensMaxProps || (h.fingers != 0 && h.fingers != kXsensFingerSegments)) return false;
  layout = Layout{false, h.fingers != 0, h.props};
  return true;
}

DropReason QuaternionLayout(const Header& first, size_t items, Layout& layout) {
  if (items == 1) {
    layout = Layout{true, false, 0};
    return DropReason::kNone;
  }
  Header counts = first;
  if (counts.body == 0 && counts.props == 0 && counts.fingers == 0) {
    // Before MVN 2019 the counts were reserved bytes: a body, and the 40 finger segments if it has more.
    counts.body = static_cast<uint8_t>(kXsensBodySegments);
    counts.fingers = items > kXsensBodySegments ? static_cast<uint8_t>(kXsensFingerSegments) : 0;
  }
  if (!HeaderLayout(counts, layout)) return DropReason::kXsensSegments;
  if (items != kXsensBodySegments + layout.props + (layout.fingers ? kXsensFingerSegments : 0)) return DropReason::kJointCountMismatch;
  return DropReason::kNone;
}

DropReason ReadQuaternionPose(std::span<const uint8_t> items, size_t count, const Layout& layout, std::span<Quat> world,
                              std::span<Vec3> position) {
  std::array<bool, kMaxItems + 1> seen{};
  Reader r(items);
  for (size_t i = 0; i < count; ++i) {
    const int32_t id = r.I32();
    const Vec3 p = r.Position();
    const Quat q = r.Rotation();
    if (!r.ok()) return DropReason::kXsensTruncated;
    const int joint = JointOf(id, layout);
    if (joint == kNoSegment || seen[static_cast<size_t>(id)]) return DropReason::kXsensSegments;
    seen[static_cast<size_t>(id)] = true;
    if (joint == kNotAJoint) continue;
    if (const DropReason bad = Check(p, q); bad != DropReason::kNone) return bad;
    world[static_cast<size_t>(joint)] = Normalized(q);
    position[static_cast<size_t>(joint)] = p;
  }
  return DropReason::kNone;
}

DropReason ReadUnityPose(std::span<const uint8_t> items, size_t count, std::span<Quat> local, std::span<Vec3> position) {
  if (count != kXsensBodySegments) return DropReason::kJointCountMismatch;
  const std::span<const int> order = XsensUnitySegmentOrder();
  std::array<bool, kXsensBodySegments> seen{};
  Reader r(items);
  for (size_t i = 0; i < count; ++i) {
    const int32_t id = r.I32();
    const Vec3 p = r.Position();
    const Quat q = r.Rotation();
    if (!r.ok()) return DropReason::kXsensTruncated;
    if (id < 1 || id > static_cast<int32_t>(kXsensBodySegments) || seen[static_cast<size_t>(id - 1)]) return DropReason::kXsensSegments;
    seen[static_cast<size_t>(id - 1)] = true;
    if (const DropReason bad = Check(p, q); bad != DropReason::kNone) return bad;
    const size_t joint = static_cast<size_t>(order[static_cast<size_t>(id - 1)]);
    local[joint] = q;
    position[joint] = p;
  }
  return DropReason::kNone;
}

void LocalRotations(const Layout& layout, std::span<const Quat> world, std::span<Quat> local) {
  const std::span<const XsensSegment> segments = XsensSegments();
  local[0] = world[0];
  for (size_t j = 1; j < layout.joints(); ++j) {
    const Quat& parent = world[static_cast<size_t>(segments[j].parent)];
    local[j] = Quat{-parent.x, -parent.y, -parent.z, parent.w} * world[j];
  }
}

float SpineFromGlobal(std::span<const Vec3> position) {
  float length = 0;
  for (size_t j = 1; j <= kHead; ++j) length += glm::length(position[j] - position[j - 1]);
  return length;
}

float SpineFromRelative(std::span<const Vec3> position) {
  float length = 0;
  for (size_t j = 1; j <= kHead; ++j) length += glm::length(position[j]);
  return length;
}

}  // namespace animera::xsens
