// SPDX-License-Identifier: MIT
//
// The editable description of a skeleton, and the builder that validates it. A Skeleton is immutable
// once built: joints are ordered parents before children, exactly one root (joint 0), unique names,
// finite offsets and unit rest rotations.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"
#include "math/axes.h"
#include "math/quat.h"
#include "rig/role.h"

namespace animera {

inline constexpr int kNoParent = -1;
// The farthest a joint (or an end site) may be from its parent, and a root from its origin, in the
// skeleton's units: a million (10 km in centimetres). Beyond it nothing is a body, and products of such
// lengths with scales run out of float.
inline constexpr float kMaxCoordinate = 1e6f;

struct Joint {
  std::string name;
  int parent = kNoParent;              // index of the parent joint; kNoParent for the root
  Vec3 offset{0.0f};                   // rest translation, in the parent joint's frame
  Quat rest_rotation = kIdentityQuat;  // rest local rotation (Maya's joint orient); identity for BVH
  std::optional<Vec3> end_site;        // BVH End Site: the tip of a leaf bone, in this joint's frame

  friend bool operator==(const Joint&, const Joint&) = default;
};

class Skeleton {
 public:
  Skeleton() = default;

  size_t size() const { return joints_.size(); }
  bool empty() const { return joints_.empty(); }
  const Joint& operator[](size_t i) const { return joints_[i]; }
  const std::vector<Joint>& joints() const { return joints_; }
  const AxisConvention& axes() const { return axes_; }
  const std::string& name() const { return name_; }
  // The humanoid role of each joint, when the file says (VRM's humanoid map): Role::kCount for a joint
  // with none. Empty when the file says nothing; joint maps then guess roles from names.
  const std::vector<Role>& roles() const { return roles_; }

  // Index of the joint with this exact name, or -1.
  int Find(std::string_view joint_name) const;
  // True when `ancestor` is `joint` or lies on its path to the root.
  bool IsAncestorOrSelf(int ancestor, int joint) const;
  int Depth(int joint) const;

  // Equal when every joint, role, the axes and the name are: the same character, wherever it came from.
  friend bool operator==(const Skeleton&, const Skeleton&) = default;

 private:
  friend class SkeletonBuilder;
  std::string name_;
  AxisConvention axes_;
  std::vector<Joint> joints_;
  std::vector<Role> roles_;
};

// Collects joints and checks them. Parents may be given by name or by insertion index.
class SkeletonBuilder {
 public:
  explicit SkeletonBuilder(std::string name = {}) : name_(std::move(name)) {}

  SkeletonBuilder& SetAxes(const AxisConvention& axes) { axes_ = axes; return *this; }
  // One role per joint in insertion order (Role::kCount: none); each role at most once.
  SkeletonBuilder& SetRoles(std::vector<Role> roles) { roles_ = std::move(roles); return *this; }
  // Adds a joint whose parent is named (empty for the root). Returns its index in insertion order.
  size_t Add(std::string name, std::string parent, Vec3 offset, Quat rest_rotation = kIdentityQuat,
             std::optional<Vec3> end_site = std::nullopt);
  // Adds a joint whose parent is given by insertion index (kNoParent for the root).
  size_t Add(Joint joint);

  // Validates and returns the skeleton, joints in insertion order (which must list parents first).
  // `where` prefixes every error message, e.g. the file name.
  Result<Skeleton> Build(std::string_view where = {}) const;

 private:
  struct Pending {
    Joint joint;
    std::string parent_name;
    bool parent_by_name = false;
  };
  std::string name_;
  AxisConvention axes_;
  std::vector<Pending> pending_;
  std::vector<Role> roles_;
};

// Rest-pose world transforms (rotation and position) of every joint, computed in double.
struct RestPose {
  std::vector<glm::dquat> world_rotation;
  std::vector<glm::dvec3> world_position;
};
RestPose ComputeRestPose(const Skeleton& skeleton);
// Same, with replacement rest local rotations (used for aligned rest poses).
RestPose ComputeRestPose(const Skeleton& skeleton, const std::vector<glm::dquat>& rest_local);

}  // namespace animera
