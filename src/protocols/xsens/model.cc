// SPDX-License-Identifier: MIT
#include "protocols/xsens/model.h"

#include "math/axes.h"
#include "rig/xsens_skeleton.h"

namespace animera::xsens {

AxisConvention ModelAxes(const Model& model) {
  AxisConvention axes = model.unity ? kUnityAxes : kXsensAxes;
  axes.units_per_meter = model.units_per_meter;
  return axes;
}

Result<Skeleton> BuildSkeleton(const Model& model, const TPose& tpose, const std::string& where) {
  const AxisConvention axes = ModelAxes(model);
  SkeletonBuilder builder("xsens");
  builder.SetAxes(axes);
  if (model.layout.object) {
    builder.Add("Object", "", Vec3(0.0f));
    return builder.Build(where);
  }
  AxisConvention mvn = kXsensAxes;
  mvn.units_per_meter = model.units_per_meter;
  const AxisChange change = AxisChange::Between(mvn, axes);
  const Skeleton& fallback = model.layout.fingers ? XsensSkeletonWithFingers() : XsensSkeleton();
  const float unit = static_cast<float>(model.units_per_meter);
  const std::span<const XsensSegment> segments = XsensSegments();
  for (size_t j = 0; j < model.layout.joints(); ++j) {
    const int parent = segments[j].parent;
    const bool placed = tpose.taken && tpose.has_origin[j] && (parent == kNoParent || tpose.has_origin[static_cast<size_t>(parent)]);
    Vec3 offset = fallback[j].offset * unit;
    std::optional<Vec3> tip;
    if (fallback[j].end_site) tip = *fallback[j].end_site * unit;
    if (placed) {
      offset = parent == kNoParent ? tpose.origin[j] : tpose.origin[j] - tpose.origin[static_cast<size_t>(parent)];
      if (tpose.tip[j]) tip = tpose.tip[j];
    }
    if (tip) tip = change.Position(*tip);
    builder.Add(std::string(segments[j].name), parent == kNoParent ? "" : std::string(segments[static_cast<size_t>(parent)].name),
                change.Position(offset), kIdentityQuat, tip);
  }
  return builder.Build(where);
}

}  // namespace animera::xsens
