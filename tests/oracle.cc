// SPDX-License-Identifier: MIT
#include "oracle.h"

#include <glm/gtc/quaternion.hpp>
#include <glm/matrix.hpp>

namespace animera::test {

std::vector<glm::dquat> ToDouble(std::span<const Quat> q) {
  std::vector<glm::dquat> out;
  for (const Quat& x : q) out.push_back(ToGlmD(x));
  return out;
}

std::vector<glm::dmat3> WorldRotations(const Skeleton& skeleton, std::span<const glm::dquat> local) {
  std::vector<glm::dmat3> world(skeleton.size());
  for (size_t i = 0; i < skeleton.size(); ++i) {
    const glm::dmat3 l = glm::mat3_cast(glm::normalize(local[i]));
    world[i] = skeleton[i].parent == kNoParent ? l : world[skeleton[i].parent] * l;
  }
  return world;
}

std::vector<glm::dvec3> WorldPositions(const Skeleton& skeleton, std::span<const glm::dquat> local,
                                       const glm::dvec3& root_translation) {
  const std::vector<glm::dmat3> world = WorldRotations(skeleton, local);
  std::vector<glm::dvec3> position(skeleton.size());
  for (size_t i = 0; i < skeleton.size(); ++i) {
    const int p = skeleton[i].parent;
    position[i] = p == kNoParent ? root_translation : position[p] + world[p] * glm::dvec3(skeleton[i].offset);
  }
  return position;
}

namespace {

std::vector<glm::dquat> RestLocal(const Skeleton& skeleton) {
  std::vector<glm::dquat> rest;
  for (const Joint& j : skeleton.joints()) rest.push_back(ToGlmD(j.rest_rotation));
  return rest;
}

// The conversion's orthogonal part (a rotation, or a rotation with a mirror), without the unit scale.
glm::dmat3 Orthogonal(const glm::dmat3& m) { return m / glm::length(m[0]); }

}  // namespace

std::vector<glm::dquat> OracleRetarget(const OracleRig& rig, std::span<const Quat> source_local) {
  const Skeleton& source = *rig.source;
  const Skeleton& target = *rig.target;
  const std::vector<glm::dquat> pose = ToDouble(source_local);
  const std::vector<glm::dmat3> g = WorldRotations(source, pose);
  const std::vector<glm::dmat3> g0 = WorldRotations(source, RestLocal(source));
  const glm::dmat3 c = Orthogonal(rig.conversion);
  const std::vector<glm::dmat3> h0 = WorldRotations(target, rig.target_rest_local);

  std::vector<glm::dmat3> h(target.size());
  std::vector<glm::dquat> out(target.size());
  for (size_t j = 0; j < target.size(); ++j) {
    const int p = target[j].parent;
    const glm::dmat3 parent = p == kNoParent ? glm::dmat3(1.0) : h[p];
    const int s = rig.source_of_target[j];
    if (s >= 0) {
      // The source joint's world delta from rest, seen in target coordinates (c^T = c^-1 even for a mirror).
      const glm::dmat3 delta = c * (g[s] * glm::transpose(g0[s])) * glm::transpose(c);
      h[j] = delta * h0[j];
    } else {
      h[j] = parent * glm::mat3_cast(glm::normalize(rig.target_rest_local[j]));
    }
    out[j] = glm::quat_cast(glm::transpose(parent) * h[j]);
  }
  return out;
}

glm::dvec3 OracleRootTranslation(const OracleRig& rig, std::span<const Quat> source_local,
                                 const Vec3& source_root_translation, int source_joint, int joint) {
  const std::vector<glm::dvec3> p = WorldPositions(*rig.source, ToDouble(source_local), glm::dvec3(source_root_translation));
  const glm::dvec3 world = rig.root_scale * Orthogonal(rig.conversion) * p[source_joint];
  const int parent = (*rig.target)[joint].parent;
  if (parent == kNoParent) return world;
  const std::vector<glm::dmat3> h0 = WorldRotations(*rig.target, rig.target_rest_local);
  const std::vector<glm::dvec3> p0 = WorldPositions(*rig.target, rig.target_rest_local,
                                                    glm::dvec3((*rig.target)[0].offset));
  return glm::transpose(h0[parent]) * (world - p0[parent]);
}

}  // namespace animera::test
