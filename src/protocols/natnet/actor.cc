// SPDX-License-Identifier: MIT
#include "protocols/natnet/actor.h"

#include <algorithm>
#include <cmath>

#include "protocols/ingress.h"
#include "rig/natnet_skeleton.h"

namespace animera::natnet {
namespace {

// A skeleton's bones are told apart by the low 16 bits of their ids (frames put the skeleton's id in
// the high ones); a rigid body by its whole id.
int32_t KeyOf(ActorDescription::Kind kind, int32_t id) { return kind == ActorDescription::Kind::kSkeleton ? (id & 0xFFFF) : id; }

bool Finite(const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

std::string JointName(const BoneDescription& bone, const std::string& skeleton) {
  std::string_view name = bone.name;
  // Motive can prefix each bone with its skeleton's name ("Performer_Hip"): the bone is "Hip".
  if (name.size() > skeleton.size() + 1 && name.starts_with(skeleton) && name[skeleton.size()] == '_') {
    name.remove_prefix(skeleton.size() + 1);
  }
  return name.empty() ? "bone_" + std::to_string(bone.id) : std::string(name);
}

Quat Conjugate(const Quat& q) { return Quat{-q.x, -q.y, -q.z, q.w}; }

constexpr float kLocalTolerance = 1e-3f;  // metres: how near a bone's position is to its offset in local coordinates

}  // namespace

DropReason Actor::Build(const ActorDescription& d, const std::string& stream) {
  const size_t n = d.bones.size();
  if (n == 0 || n > kMaxJoints) return DropReason::kBadSkeleton;
  std::vector<std::pair<int32_t, int>> keys(n);  // (key, description index), sorted
  for (size_t i = 0; i < n; ++i) keys[i] = {KeyOf(d.kind, d.bones[i].id), static_cast<int>(i)};
  std::sort(keys.begin(), keys.end());
  for (size_t i = 1; i < n; ++i) {
    if (keys[i].first == keys[i - 1].first) return DropReason::kBadSkeleton;  // one bone id twice
  }
  const auto find = [&](int32_t key) {
    const auto it = std::lower_bound(keys.begin(), keys.end(), std::pair<int32_t, int>{key, -1});
    return it != keys.end() && it->first == key ? it->second : -1;
  };
  // Each bone's parent by its id; an id that names no other bone makes the root.
  std::vector<int> parent(n, -1);
  size_t roots = 0;
  for (size_t i = 0; i < n; ++i) {
    const int p = d.kind == ActorDescription::Kind::kSkeleton ? find(KeyOf(d.kind, d.bones[i].parent)) : -1;
    parent[i] = p == static_cast<int>(i) ? -1 : p;
    if (parent[i] < 0) ++roots;
  }
  if (roots != 1) return DropReason::kBadSkeleton;
  // Parents first, in the description's order otherwise: each bone after the chain above it.
  std::vector<uint8_t> state(n, 0);  // 0 not placed, 1 on the chain being walked, 2 placed
  std::vector<int> order, chain;
  for (size_t i = 0; i < n; ++i) {
    chain.clear();
    int j = static_cast<int>(i);
    while (j >= 0 && state[static_cast<size_t>(j)] == 0) {
      state[static_cast<size_t>(j)] = 1;
      chain.push_back(j);
      j = parent[static_cast<size_t>(j)];
    }
    if (j >= 0 && state[static_cast<size_t>(j)] == 1) return DropReason::kBadSkeleton;  // a cycle
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      state[static_cast<size_t>(*it)] = 2;
      order.push_back(*it);
    }
  }
  std::vector<int> joint_of(n);
  for (size_t j = 0; j < n; ++j) joint_of[static_cast<size_t>(order[j])] = static_cast<int>(j);

  SkeletonBuilder builder("natnet");
  builder.SetAxes(kNatNetAxes);
  std::vector<std::string> names(n);
  for (size_t i = 0; i < n; ++i) names[i] = JointName(d.bones[i], d.name);
  for (const int i : order) {
    const BoneDescription& b = d.bones[static_cast<size_t>(i)];
    Quat rest = b.rest;
    if (!Finite(b.offset) || !IsFinite(rest)) return DropReason::kNonFinite;
    if (const DropReason r = CheckRotations(std::span<Quat>(&rest, 1)); r != DropReason::kNone) return r;
    const int p = parent[static_cast<size_t>(i)];
    builder.Add(names[static_cast<size_t>(i)], p < 0 ? "" : names[static_cast<size_t>(p)], b.offset, rest);
  }
  Result<Skeleton> skeleton = builder.Build("natnet " + d.name);
  if (!skeleton) return DropReason::kBadSkeleton;

  kind_ = d.kind;
  id_ = d.id;
  name_ = d.name;
  stream_ = stream;
  skeleton_ = std::move(*skeleton);
  fingerprint_ = d.fingerprint;
  record_ids_.resize(n);
  record_joint_.resize(n);
  by_id_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    record_ids_[i] = KeyOf(d.kind, d.bones[i].id);
    record_joint_[i] = joint_of[i];
    by_id_[i] = {record_ids_[i], joint_of[i]};
  }
  std::sort(by_id_.begin(), by_id_.end());
  coordinates_ = kind_ == ActorDescription::Kind::kRigidBody ? Coordinates::kGlobal : Coordinates::kAuto;
  primed_ = false;
  incoming_.assign(n, kIdentityQuat);
  held_.assign(n, kIdentityQuat);
  rotations_.assign(n, kIdentityQuat);
  seen_.assign(n, 0);
  frames = 0;
  return DropReason::kNone;
}

int Actor::JointOf(int32_t key, size_t record) const {
  if (record < record_ids_.size() && record_ids_[record] == key) return record_joint_[record];  // in description order
  const auto it = std::lower_bound(by_id_.begin(), by_id_.end(), std::pair<int32_t, int>{key, -1});
  return it != by_id_.end() && it->first == key ? it->second : -1;
}

bool Actor::Take(const BodyRecord& b, size_t k, Vec3& root) {
  const int j = JointOf(KeyOf(kind_, b.id), k);
  if (j < 0 || seen_[static_cast<size_t>(j)]) return false;
  seen_[static_cast<size_t>(j)] = 1;
  any_tracked_ |= b.tracked;
  incoming_[static_cast<size_t>(j)] = b.tracked || !primed_ ? b.rotation : held_[static_cast<size_t>(j)];
  if (j == 0) {
    root = b.position;
  } else if (b.tracked) {
    const Vec3 d = b.position - skeleton_[static_cast<size_t>(j)].offset;
    offsets_match_ &= std::abs(d.x) <= kLocalTolerance && std::abs(d.y) <= kLocalTolerance && std::abs(d.z) <= kLocalTolerance;
  }
  return true;
}

DropReason Actor::Pose(Reader& records, uint32_t count, const Layout& layout, Coordinates setting, Vec3& root) {
  std::fill(seen_.begin(), seen_.end(), 0);
  any_tracked_ = false;
  offsets_match_ = true;
  bool known = true;
  for (uint32_t k = 0; k < count; ++k) {  // every record is read, so the section goes on after this skeleton
    const BodyRecord b = ReadBody(records, layout);
    if (known && k < record_ids_.size()) known = Take(b, k, root);
  }
  if (count != record_ids_.size()) return DropReason::kJointCountMismatch;
  if (!known) return DropReason::kNatNetBones;
  return Finish(setting, root);
}

DropReason Actor::Pose(const BodyRecord& record, Vec3& root) {
  std::fill(seen_.begin(), seen_.end(), 0);
  any_tracked_ = false;
  offsets_match_ = true;
  if (!Take(record, 0, root)) return DropReason::kNatNetBones;
  return Finish(Coordinates::kGlobal, root);
}

DropReason Actor::Finish(Coordinates setting, const Vec3& root) {
  if (!any_tracked_) return DropReason::kNatNetUntracked;
  if (!Finite(root)) return DropReason::kNonFinite;
  if (const DropReason r = CheckRotations(incoming_); r != DropReason::kNone) return r;
  held_.swap(incoming_);
  primed_ = true;
  if (setting != Coordinates::kAuto) {
    coordinates_ = setting;
  } else if (coordinates_ == Coordinates::kAuto) {
    coordinates_ = skeleton_.size() > 1 && offsets_match_ ? Coordinates::kLocal : Coordinates::kGlobal;
  }
  if (coordinates_ == Coordinates::kLocal) {
    std::copy(held_.begin(), held_.end(), rotations_.begin());
  } else {
    rotations_[0] = held_[0];
    for (size_t j = 1; j < held_.size(); ++j) {
      rotations_[j] = Conjugate(held_[static_cast<size_t>(skeleton_[j].parent)]) * held_[j];
    }
  }
  ++frames;
  return DropReason::kNone;
}

}  // namespace animera::natnet
