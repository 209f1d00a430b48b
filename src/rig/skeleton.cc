// SPDX-License-Identifier: MIT
#include "rig/skeleton.h"

#include <cmath>
#include <unordered_map>

#include "base/text_reader.h"

namespace animera {

int Skeleton::Find(std::string_view joint_name) const {
  for (size_t i = 0; i < joints_.size(); ++i) {
    if (joints_[i].name == joint_name) return static_cast<int>(i);
  }
  return -1;
}

bool Skeleton::IsAncestorOrSelf(int ancestor, int joint) const {
  for (int j = joint; j != kNoParent; j = joints_[j].parent) {
    if (j == ancestor) return true;
  }
  return false;
}

int Skeleton::Depth(int joint) const {
  int depth = 0;
  for (int j = joints_[joint].parent; j != kNoParent; j = joints_[j].parent) ++depth;
  return depth;
}

size_t SkeletonBuilder::Add(std::string name, std::string parent, Vec3 offset, Quat rest_rotation,
                            std::optional<Vec3> end_site) {
  Pending p;
  p.joint = Joint{std::move(name), kNoParent, offset, rest_rotation, end_site};
  p.parent_name = std::move(parent);
  p.parent_by_name = true;
  pending_.push_back(std::move(p));
  return pending_.size() - 1;
}

size_t SkeletonBuilder::Add(Joint joint) {
  pending_.push_back(Pending{std::move(joint), {}, false});
  return pending_.size() - 1;
}

namespace {

bool IsFinite(const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

}  // namespace

Result<Skeleton> SkeletonBuilder::Build(std::string_view where) const {
  const std::string prefix = where.empty() ? std::string() : std::string(where) + ": ";
  auto fail = [&](const std::string& joint, const std::string& what) {
    return MakeError(prefix + "joint " + QuotedName(joint) + ": " + what);
  };
  if (pending_.empty()) return MakeError(prefix + "skeleton has no joints");

  std::unordered_map<std::string, size_t> by_name;
  for (size_t i = 0; i < pending_.size(); ++i) {
    const Joint& j = pending_[i].joint;
    if (j.name.empty()) return MakeError(prefix + "joint #" + std::to_string(i) + " has no name");
    if (!by_name.emplace(j.name, i).second) return fail(j.name, "name is used by more than one joint");
  }

  // Resolve parents to insertion indices.
  std::vector<int> parent(pending_.size(), kNoParent);
  int root = -1;
  for (size_t i = 0; i < pending_.size(); ++i) {
    const Pending& p = pending_[i];
    if (p.parent_by_name) {
      if (!p.parent_name.empty()) {
        auto it = by_name.find(p.parent_name);
        if (it == by_name.end()) return fail(p.joint.name, "parent " + QuotedName(p.parent_name) + " does not exist");
        parent[i] = static_cast<int>(it->second);
      }
    } else {
      parent[i] = p.joint.parent;
      if (parent[i] != kNoParent && (parent[i] < 0 || parent[i] >= static_cast<int>(pending_.size()))) {
        return fail(p.joint.name, "parent index " + std::to_string(parent[i]) + " is out of range");
      }
    }
    if (parent[i] == static_cast<int>(i)) return fail(p.joint.name, "is its own parent");
    if (parent[i] == kNoParent) {
      if (root != -1) {
        return fail(p.joint.name, "is a second root (the first is " + QuotedName(pending_[root].joint.name) +
                                      "); a skeleton has exactly one root");
      }
      root = static_cast<int>(i);
    }
  }
  // Joint order is part of the wire contract (frames carry rotations in it), so it is checked, never
  // changed: every parent must come before its children, which also rules out cycles.
  for (size_t i = 0; i < pending_.size(); ++i) {
    if (parent[i] == kNoParent || parent[i] < static_cast<int>(i)) continue;
    std::string path = pending_[i].joint.name;
    std::vector<bool> seen(pending_.size(), false);
    for (int j = static_cast<int>(i); j != kNoParent && !seen[j]; j = parent[j]) {
      seen[j] = true;
      if (j != static_cast<int>(i)) path += " -> " + pending_[j].joint.name;
      if (parent[j] == static_cast<int>(i)) {
        return fail(pending_[i].joint.name, "parent cycle " + path + " -> " + pending_[i].joint.name);
      }
    }
    return fail(pending_[i].joint.name, "parent " + QuotedName(pending_[parent[i]].joint.name) +
                                            " comes after it; list parents before children");
  }

  Skeleton skeleton;
  skeleton.name_ = name_;
  skeleton.axes_ = axes_;
  skeleton.joints_.reserve(pending_.size());
  for (size_t i = 0; i < pending_.size(); ++i) {
    Joint j = pending_[i].joint;
    j.parent = parent[i];
    if (!IsFinite(j.offset)) return fail(j.name, "offset is not finite");
    if (j.end_site && !IsFinite(*j.end_site)) return fail(j.name, "end site is not finite");
    const auto beyond = [](const Vec3& v) {
      return std::abs(v.x) > kMaxCoordinate || std::abs(v.y) > kMaxCoordinate || std::abs(v.z) > kMaxCoordinate;
    };
    if (beyond(j.offset) || (j.end_site && beyond(*j.end_site))) {
      return fail(j.name, "offset or end site is more than " + std::to_string(static_cast<long>(kMaxCoordinate)) +
                              " units from its parent");
    }
    if (!IsFinite(j.rest_rotation)) return fail(j.name, "rest rotation is not finite");
    const float norm = Norm(j.rest_rotation);
    if (std::abs(norm - 1.0f) > 1e-3f) {
      return fail(j.name, "rest rotation is not a unit quaternion (norm " + std::to_string(norm) + ")");
    }
    // Renormalise within the tolerance so later products stay unit to float precision.
    j.rest_rotation = Quat{j.rest_rotation.x / norm, j.rest_rotation.y / norm, j.rest_rotation.z / norm,
                           j.rest_rotation.w / norm};
    skeleton.joints_.push_back(std::move(j));
  }
  if (!roles_.empty()) {
    if (roles_.size() != pending_.size()) {
      return MakeError(prefix + std::to_string(roles_.size()) + " humanoid roles for " + std::to_string(pending_.size()) +
                       " joints");
    }
    std::vector<int> holder(static_cast<size_t>(Role::kCount), -1);
    for (size_t i = 0; i < roles_.size(); ++i) {
      if (roles_[i] == Role::kCount) continue;
      int& h = holder[static_cast<size_t>(roles_[i])];
      if (h >= 0) {
        return fail(pending_[i].joint.name, "is the " + std::string(RoleName(roles_[i])) + ", and so is " +
                                                QuotedName(pending_[static_cast<size_t>(h)].joint.name));
      }
      h = static_cast<int>(i);
    }
    skeleton.roles_ = roles_;
  }
  return skeleton;
}

RestPose ComputeRestPose(const Skeleton& skeleton) {
  std::vector<glm::dquat> local(skeleton.size());
  for (size_t i = 0; i < skeleton.size(); ++i) local[i] = ToGlmD(skeleton[i].rest_rotation);
  return ComputeRestPose(skeleton, local);
}

RestPose ComputeRestPose(const Skeleton& skeleton, const std::vector<glm::dquat>& rest_local) {
  RestPose pose;
  pose.world_rotation.resize(skeleton.size());
  pose.world_position.resize(skeleton.size());
  for (size_t i = 0; i < skeleton.size(); ++i) {
    const int p = skeleton[i].parent;
    const glm::dvec3 offset(skeleton[i].offset);
    if (p == kNoParent) {
      pose.world_rotation[i] = rest_local[i];
      pose.world_position[i] = offset;
    } else {
      pose.world_rotation[i] = pose.world_rotation[p] * rest_local[i];
      pose.world_position[i] = pose.world_position[p] + pose.world_rotation[p] * offset;
    }
  }
  return pose;
}

}  // namespace animera
