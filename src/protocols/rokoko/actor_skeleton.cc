// SPDX-License-Identifier: MIT
#include "protocols/rokoko/actor_skeleton.h"

#include <cmath>
#include <cstring>
#include <vector>

#include "rig/rokoko_skeleton.h"

namespace animera::rokoko {
namespace {

// Which joints scale with the legs: the upper legs and all below them.
struct Parts {
  std::vector<bool> leg;
  double hip_height = 0, top_height = 0;  // the built-in's, metres
};

const Parts& BuiltInParts() {
  static const Parts parts = [] {
    const Skeleton& s = RokokoSkeleton();
    Parts p;
    const int left = s.Find("leftUpLeg"), right = s.Find("rightUpLeg"), head = s.Find("head");
    for (size_t j = 0; j < s.size(); ++j) {
      p.leg.push_back(s.IsAncestorOrSelf(left, static_cast<int>(j)) || s.IsAncestorOrSelf(right, static_cast<int>(j)));
    }
    const RestPose rest = ComputeRestPose(s);
    p.hip_height = rest.world_position[0].y;
    p.top_height = (rest.world_position[head] + rest.world_rotation[head] * glm::dvec3(*s[head].end_site)).y;
    return p;
  }();
  return parts;
}

double Snap(double factor) { return std::abs(factor - 1.0) <= 1e-4 ? 1.0 : factor; }

// The length in float, or false when it is beyond a skeleton's reach (or not finite).
bool Scaled(const Vec3& v, double factor, Vec3& out) {
  const glm::dvec3 d = glm::dvec3(v) * factor;
  for (int i = 0; i < 3; ++i) {
    if (!(std::abs(d[i]) <= static_cast<double>(kMaxCoordinate))) return false;
  }
  out = Vec3(d);
  return true;
}

}  // namespace

BodyScale ScaleFor(double hip_height, double total_height) {
  const Parts& p = BuiltInParts();
  if (!(hip_height > 0)) return {};
  BodyScale s;
  s.legs = Snap(hip_height / p.hip_height);
  s.upper = total_height > hip_height ? Snap((total_height - hip_height) / (p.top_height - p.hip_height)) : s.legs;
  return s;
}

Result<Skeleton> ScaledSkeleton(const BodyScale& scale) {
  const Skeleton& built_in = RokokoSkeleton();
  if (scale == BodyScale{}) return built_in;
  const Parts& p = BuiltInParts();
  SkeletonBuilder builder(built_in.name());
  builder.SetAxes(built_in.axes());
  for (size_t j = 0; j < built_in.size(); ++j) {
    Joint joint = built_in[j];
    const double factor = j == 0 || p.leg[j] ? scale.legs : scale.upper;
    Vec3 end(0.0f);
    if (!Scaled(joint.offset, factor, joint.offset) || (joint.end_site && !Scaled(*joint.end_site, factor, end))) {
      return MakeError("a Rokoko actor scaled by " + std::to_string(factor) + " is beyond a skeleton's reach");
    }
    if (joint.end_site) joint.end_site = end;
    builder.Add(std::move(joint));
  }
  return builder.Build("a Rokoko actor");
}

uint64_t Fingerprint(const BodyScale& scale) {
  uint64_t legs = 0, upper = 0;
  std::memcpy(&legs, &scale.legs, 8);
  std::memcpy(&upper, &scale.upper, 8);
  const uint64_t h = (legs * 0x9E3779B97F4A7C15ull) ^ (upper + 0x632BE59BD9B4E019ull + (legs << 6) + (legs >> 2));
  return h == 0 ? 1 : h;
}

}  // namespace animera::rokoko
