// SPDX-License-Identifier: MIT
//
// The per-output contacts pass: after the kernel, each frame, it finds the source's foot contacts,
// plants the target's feet where each contact began and reaches them with two-bone IK on the legs
// (docs/contacts.md). Its state is the previous frame's and a bounded floor estimate: fixed in size,
// set up at construction, so Run allocates nothing, throws nothing and takes no locks. Live outputs and
// the offline retarget run this same class frame by frame, so they agree.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>

#include "contacts/contact_detector.h"
#include "contacts/contact_rig.h"
#include "math/quat.h"

namespace animera::contacts {

// The most joints from a skeleton's root to a toe that a leg may have.
inline constexpr size_t kMaxLegPath = 32;

// World rotations and positions along a leg's path of joints, from the skeleton's root.
struct PathPose {
  std::array<glm::quat, kMaxLegPath> rotation;
  std::array<glm::vec3, kMaxLegPath> position;
};

// One foot's state, readable for tests and benchmarks. Positions are target world ones unless named
// source.
struct FootState {
  bool ankle_contact = false, toe_contact = false;  // the source's, this frame
  bool planted = false;       // the source foot is in contact (either point)
  bool on_toe = false;        // planted (or last planted) on the toe only: its goal follows the toe's lock
  bool ankle_locked = false, toe_locked = false;
  float weight = 0;           // 0: the kernel's leg; 1: fully planted (the blend between)
  glm::vec3 ankle_lock{0.0f}, toe_lock{0.0f};       // where each point was planted
  glm::vec3 source_ankle{0.0f}, source_toe{0.0f};  // this frame's source positions (source units)
  glm::vec3 ankle_out{0.0f}, toe_out{0.0f};        // as this pass left them
  bool raised = false;  // this frame's goal was out of the leg's reach and raised until in reach
  bool lifted = false;  // this frame's goal was lifted so no point is below the floor
};

class ContactsPass {
 public:
  explicit ContactsPass(ContactRig rig);

  // Forgets the frames seen: the next one starts a new take (a source restart).
  void Reset();
  // One frame. `source` and `source_root` are its input to the kernel, `time_ns` its instant (any clock
  // that advances with the source's frames); `target` is the kernel's output for it and is changed in
  // place on the legs; `target_root` is the translation the kernel gave the target's root joint.
  // Frames whose sizes differ from the rig's are left as they are. Returns the target root's
  // translation to send: `target_root`, lowered along up while a planted leg cannot reach its goal.
  Vec3 Run(std::span<const Quat> source, Vec3 source_root, int64_t time_ns, std::span<Quat> target, Vec3 target_root);

  const ContactRig& rig() const { return rig_; }
  const FootState& foot(int side) const { return feet_[side]; }
  // A contact point: the ankle, or the toe.
  static constexpr int kAnkle = 0, kToe = 1;
  // The height of a point when its foot is planted: the source's (its floor, along the source's up
  // axis, in source units) and the target's (the source's times the root scale, target units).
  float source_contact_height(int side, int point) const { return floors_[side * 2 + point].floor(); }
  float contact_height(int side, int point) const { return source_contact_height(side, point) * rig_.target_floor_scale; }
  // A point's height while in contact, the median over its recent contact frames (target units): the
  // floor a foot is kept above (LiftAboveFloor). 0 until the point has been in contact.
  float planted_height(int side, int point) const { return planted_heights_[side * 2 + point].floor() * rig_.target_floor_scale; }

 private:
  // One leg's goal this frame (its state updated), then the IK reaching it with the pelvis lowered.
  void PlanLeg(int side, float dt, std::span<const Quat> target, Vec3 target_root);
  void ReachLeg(int side, float pelvis_drop, std::span<Quat> target);
  // A foot whose ankle or toe the plan would put below the floor is lifted along up until neither is:
  // no point lower than its planted height, or than the source's own point if that is lower. Of a
  // planted foot only the points in contact count (a foot settling onto the floor from below).
  void LiftAboveFloor(int side);
  // This frame's source height of a point, scaled to the target.
  float SourceHeight(int side, int point) const {
    const FootState& f = feet_[side];
    return glm::dot(point == kAnkle ? f.source_ankle : f.source_toe, rig_.source_up) * rig_.target_floor_scale;
  }

  ContactRig rig_;
  ContactThresholds thresholds_;
  std::array<FloorEstimate, 4> floors_;  // per foot, ankle then toe
  // Per point, as floors_: the median of its height over the frames it is in contact (source units
  // along up), sampled as floors_ are; the floor a foot is kept above.
  std::array<FloorEstimate, 4> planted_heights_{FloorEstimate(2), FloorEstimate(2), FloorEstimate(2), FloorEstimate(2)};
  std::array<FootState, 2> feet_;
  // A leg's plan between PlanLeg and ReachLeg: its FK, the ankle's goal, the foot's world rotation, the
  // leg's full reach and soft band, and how far the pelvis must come down for the goal to be in reach.
  struct LegPlan {
    PathPose fk;
    glm::vec3 goal{0.0f};
    glm::quat foot_world{1, 0, 0, 0};
    float full = 0, soft = 0, drop = 0;
    bool active = false;
  };
  std::array<LegPlan, 2> plans_;
  float pelvis_drop_ = 0;     // target units, along up
  int32_t root_in_path_ = -1;  // where the root joint is on both legs' paths (-1: not on them, no drop)
  bool primed_ = false;
  int64_t last_time_ns_ = 0;
};

// The built retarget, with its contacts pass when the options ask for one (the root scale then the
// legs' length ratio unless given).
struct ContactRetarget {
  Retarget retarget;
  std::unique_ptr<ContactsPass> contacts;  // null: contacts off
};
Result<ContactRetarget> BuildContactRetarget(const Skeleton& source, const Skeleton& target, const JointMap& map,
                                             const RetargetOptions& options);

}  // namespace animera::contacts
