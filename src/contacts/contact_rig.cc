// SPDX-License-Identifier: MIT
#include "contacts/contact_rig.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

namespace animera::contacts {
namespace {

constexpr Role kLegRoles[2][4] = {{Role::kLeftUpperLeg, Role::kLeftLowerLeg, Role::kLeftFoot, Role::kLeftToes},
                                  {Role::kRightUpperLeg, Role::kRightLowerLeg, Role::kRightFoot, Role::kRightToes}};

// Per leg, the target joints playing upper leg, lower leg, foot and toes (-1: none).
using LegJoints = std::array<std::array<int, 4>, 2>;

Result<LegJoints> FindLegs(const Skeleton& source, const Skeleton& target, const JointMap& map) {
  const std::vector<Role> roles = AutoRoles(target);
  LegJoints legs;
  for (int side = 0; side < 2; ++side) {
    for (int k = 0; k < 4; ++k) {
      const auto it = std::find(roles.begin(), roles.end(), kLegRoles[side][k]);
      legs[side][k] = it == roles.end() ? -1 : static_cast<int>(it - roles.begin());
      if (k == 3) continue;  // toes are optional
      const std::string role(RoleName(kLegRoles[side][k]));
      if (legs[side][k] < 0) return MakeError("contacts: target '" + target.name() + "' has no joint playing " + role);
      const int j = legs[side][k];
      if (map.source_of_target[j] < 0) {
        return MakeError("contacts: target joint '" + target[j].name + "' (" + role + ") reads no source joint in the map");
      }
      if (k > 0 && !target.IsAncestorOrSelf(legs[side][k - 1], j)) {
        return MakeError("contacts: target joint '" + target[j].name + "' (" + role + ") is not below '" +
                         target[legs[side][k - 1]].name + "'");
      }
      const int s = map.source_of_target[j], above = map.source_of_target[legs[side][k == 0 ? 0 : k - 1]];
      if (k > 0 && (s == above || !source.IsAncestorOrSelf(above, s))) {
        return MakeError("contacts: source joint '" + source[s].name + "' (read by '" + target[j].name + "') is not below '" +
                         source[above].name + "'");
      }
    }
    const int toe = legs[side][3];
    if (toe >= 0 && (!target.IsAncestorOrSelf(legs[side][2], toe) || toe == legs[side][2])) legs[side][3] = -1;
  }
  return legs;
}

std::vector<uint32_t> PathTo(const Skeleton& s, int joint) {
  std::vector<uint32_t> path;
  for (int j = joint; j != kNoParent; j = s[j].parent) path.push_back(static_cast<uint32_t>(j));
  std::reverse(path.begin(), path.end());
  return path;
}

uint32_t IndexIn(const std::vector<uint32_t>& path, int joint) {
  return static_cast<uint32_t>(std::find(path.begin(), path.end(), static_cast<uint32_t>(joint)) - path.begin());
}

double LegLength(const RestPose& rest, int upper, int lower, int foot) {
  return glm::length(rest.world_position[lower] - rest.world_position[upper]) +
         glm::length(rest.world_position[foot] - rest.world_position[lower]);
}

// The first child of `joint`, or -1.
int FirstChild(const Skeleton& s, int joint) {
  for (size_t i = static_cast<size_t>(joint) + 1; i < s.size(); ++i) {
    if (s[i].parent == joint) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace

Result<double> LegLengthRatio(const Skeleton& source, const Skeleton& target, const JointMap& map) {
  Result<LegJoints> legs = FindLegs(source, target, map);
  if (!legs) return legs.error();
  const RestPose source_rest = ComputeRestPose(source), target_rest = ComputeRestPose(target);
  double s = 0, t = 0;
  for (const auto& leg : *legs) {
    const std::vector<int>& m = map.source_of_target;
    t += LegLength(target_rest, leg[0], leg[1], leg[2]);
    s += LegLength(source_rest, m[leg[0]], m[leg[1]], m[leg[2]]);
  }
  if (!(s > 0) || !(t > 0)) return MakeError("contacts: a leg of '" + (s > 0 ? target : source).name() + "' has no length");
  return t / s;
}

Result<ContactRig> BuildContactRig(const Skeleton& source, const Skeleton& target, const JointMap& map,
                                   const Retarget& retarget, const RetargetOptions& options) {
  Result<LegJoints> legs = FindLegs(source, target, map);
  if (!legs) return legs.error();
  const std::vector<int>& m = map.source_of_target;
  ContactRig rig;
  rig.settings.blend_seconds = std::max(0.0, options.contact_blend_seconds);
  rig.source_joint_count = static_cast<uint32_t>(source.size());
  rig.target_joint_count = static_cast<uint32_t>(target.size());
  for (const Joint& j : source.joints()) rig.source_offsets.push_back(j.offset);
  for (const Joint& j : target.joints()) rig.target_offsets.push_back(j.offset);
  rig.target_root_joint = retarget.table.root.target_joint;
  const AxisConvention source_axes = options.source_axes.value_or(source.axes());
  const AxisConvention target_axes = options.target_axes.value_or(target.axes());
  const glm::dvec3 source_up = AxisVector(source_axes.up), target_up = AxisVector(target_axes.up);
  rig.source_up = glm::vec3(source_up);
  rig.target_up = glm::vec3(target_up);
  rig.target_floor_scale = static_cast<float>(retarget.root_scale);

  const RestPose source_rest = ComputeRestPose(source);
  std::vector<glm::dquat> aligned_local;
  for (const Quat& q : retarget.target_rest_local) aligned_local.push_back(ToGlmD(q));
  const RestPose target_rest = ComputeRestPose(target, aligned_local);
  const glm::dvec3 forward = AxisVector(target_axes.forward);
  double source_legs = 0;
  for (int side = 0; side < 2; ++side) {
    const auto& joints = (*legs)[side];
    LegRig& leg = rig.legs[side];
    const int toe = joints[3], foot = joints[2];
    leg.target_path = PathTo(target, toe >= 0 ? toe : foot);
    leg.upper = IndexIn(leg.target_path, joints[0]);
    leg.lower = IndexIn(leg.target_path, joints[1]);
    leg.foot = IndexIn(leg.target_path, foot);
    leg.toe = toe >= 0 ? static_cast<int32_t>(IndexIn(leg.target_path, toe)) : -1;
    if (toe >= 0) {
      leg.toe_offset = glm::vec3(glm::conjugate(target_rest.world_rotation[foot]) *
                                 (target_rest.world_position[toe] - target_rest.world_position[foot]));
    }
    leg.bend_in_upper = glm::vec3(glm::conjugate(target_rest.world_rotation[joints[0]]) * forward);

    const int source_foot = m[foot];
    const int source_toe = toe >= 0 && m[toe] >= 0 && m[toe] != source_foot ? m[toe] : FirstChild(source, source_foot);
    leg.source_path = PathTo(source, source_toe >= 0 ? source_toe : source_foot);
    leg.source_foot = IndexIn(leg.source_path, source_foot);
    leg.source_toe = source_toe >= 0 ? static_cast<int32_t>(IndexIn(leg.source_path, source_toe)) : -1;
    source_legs += LegLength(source_rest, m[joints[0]], m[joints[1]], source_foot);
  }
  rig.source_leg_length = static_cast<float>(source_legs / 2);
  // The hips above the upper legs, at rest, on each side (the mean of both legs).
  const int hips = retarget.table.root.target_joint, source_hips = retarget.root_source;
  if (hips >= 0 && source_hips >= 0) {
    double source_drop = 0, target_drop = 0;
    for (const auto& joints : *legs) {
      target_drop += glm::dot(target_rest.world_position[hips] - target_rest.world_position[joints[0]], target_up) / 2;
      source_drop += glm::dot(source_rest.world_position[source_hips] - source_rest.world_position[m[joints[0]]], source_up) / 2;
    }
    rig.pelvis_step = static_cast<float>(target_drop - retarget.root_scale * source_drop);
  }
  if (!(rig.source_leg_length > 0)) return MakeError("contacts: the legs of source '" + source.name() + "' have no length");
  return rig;
}

}  // namespace animera::contacts
