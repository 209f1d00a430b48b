// SPDX-License-Identifier: MIT
//
// One skeleton or rigid body that Motive streams, as one stream of ours: the skeleton built from its
// description and, per frame, its bones' records turned into full local rotations.
//
// Skeleton: the description's bones (a bone whose name starts with the skeleton's name and '_' loses
// that prefix), each under the bone its parent id names (any other parent id makes it the root: one
// root), parents first in the description's order, offsets and (4.2+) rest rotations as described,
// Motive's axes (Y up, right-handed, metres). A rigid body is a one-joint skeleton named after it.
//
// Frames. Bones are matched by the low 16 bits of their record's id (skeleton id << 16 | bone id). In
// local coordinates each record is the bone's local rotation (the root's is global); in global ones
// L = conj(W_parent) * W. Automatic coordinates are decided on the first frame after each description:
// local when every non-root bone's position equals its offset within a millimetre, as Motive's "Local"
// skeleton coordinates send them. A bone Motive did not track this frame keeps the value it had when
// last tracked; a frame with no tracked bone is dropped (kNatNetUntracked).
//
// Frame path: Pose allocates nothing; the rotations it returns stay in the actor until its next frame.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "protocols/drop_reason.h"
#include "protocols/natnet/frame.h"
#include "protocols/natnet/model_definitions.h"
#include "rig/skeleton.h"

namespace animera::natnet {

enum class Coordinates : uint8_t { kAuto, kLocal, kGlobal };

class Actor {
 public:
  // kNone and the actor ready, or the reason the description is unusable (kBadSkeleton: bones repeated,
  // cycles, no single root, too many; kNonFinite, kNotNormalized: its offsets or rest rotations).
  DropReason Build(const ActorDescription& description, const std::string& stream);

  // A skeleton's frame: `count` bone records read from `records` (a section ParseFrame checked). kNone
  // with rotations() and `root` set, or why the frame is dropped for this actor.
  DropReason Pose(Reader& records, uint32_t count, const Layout& layout, Coordinates setting, Vec3& root);
  // A rigid body's frame: its one record.
  DropReason Pose(const BodyRecord& record, Vec3& root);

  ActorDescription::Kind kind() const { return kind_; }
  int32_t id() const { return id_; }
  const std::string& name() const { return name_; }
  const std::string& stream() const { return stream_; }
  const Skeleton& skeleton() const { return skeleton_; }
  uint64_t fingerprint() const { return fingerprint_; }
  std::span<Quat> rotations() { return rotations_; }
  Coordinates coordinates() const { return coordinates_; }  // kAuto until the first frame decides
  uint64_t frames = 0;  // poses made

 private:
  int JointOf(int32_t record_id, size_t record) const;
  // Takes record k's values for its joint; false for a bone the actor does not have or has had already.
  bool Take(const BodyRecord& b, size_t k, Vec3& root);
  DropReason Finish(Coordinates setting, const Vec3& root);

  ActorDescription::Kind kind_ = ActorDescription::Kind::kSkeleton;
  int32_t id_ = 0;
  std::string name_, stream_;
  Skeleton skeleton_;
  uint64_t fingerprint_ = 0;
  std::vector<int32_t> record_ids_;  // the id each record is expected to carry, in description order
  std::vector<int> record_joint_;    // the joint of each of those
  std::vector<std::pair<int32_t, int>> by_id_;  // (id, joint), sorted: for records out of order
  Coordinates coordinates_ = Coordinates::kAuto;
  bool primed_ = false;              // held_ has a value for every bone
  bool any_tracked_ = false, offsets_match_ = true;  // of the frame being read
  std::vector<Quat> incoming_, held_, rotations_;
  std::vector<uint8_t> seen_;
};

}  // namespace animera::natnet
