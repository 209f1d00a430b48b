// SPDX-License-Identifier: MIT
#include "contacts/contacts_pass.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>

#include "contacts/two_bone_ik.h"
#include "math/swing.h"

namespace animera::contacts {
namespace {

// Longer than this between two frames and the take is taken to have restarted.
constexpr float kMaxFrameGapSeconds = 0.5f;
// The IK's smooth clamp band is never narrower than this fraction of a leg's reach.
constexpr float kNarrowestSoftBand = 0.002f;
// The pelvis is lowered at most this fraction of a leg so planted feet reach the floor.
constexpr float kMaxPelvisDrop = 0.1f;

// How far the hip must come down, along up, for a goal below it to be within `reach`: 0 when it is
// already, or when it is too far across for lowering to help.
float DropToReach(glm::vec3 hip, glm::vec3 goal, float reach, glm::vec3 up) {
  const glm::vec3 to_goal = goal - hip;
  const float below = -glm::dot(to_goal, up);
  const float across = glm::dot(to_goal, to_goal) - below * below;
  if (below <= 0 || glm::dot(to_goal, to_goal) <= reach * reach || across >= reach * reach) return 0;
  return below - std::sqrt(reach * reach - across);
}


// Forward kinematics down `path`; `translated` is the joint whose local translation is `translation`
// instead of its offset (-1: none).
void WalkPath(std::span<const uint32_t> path, std::span<const Quat> local, const std::vector<glm::vec3>& offsets,
              int32_t translated, Vec3 translation, PathPose& pose) {
  glm::quat rotation(1, 0, 0, 0);
  glm::vec3 position(0.0f);
  for (size_t i = 0; i < path.size(); ++i) {
    const uint32_t j = path[i];
    const glm::vec3 offset = static_cast<int32_t>(j) == translated ? translation : offsets[j];
    position += rotation * offset;
    rotation = rotation * ToGlm(local[j]);
    pose.rotation[i] = rotation;
    pose.position[i] = position;
  }
}

float Smoothstep(float x) { return x * x * (3.0f - 2.0f * x); }

glm::vec3 WithHeight(glm::vec3 p, glm::vec3 up, float height) { return p + up * (height - glm::dot(p, up)); }

// `foot_world` pitched, the least that keeps the rise of the foot's vector from ankle to toe
// (`toe_offset` in the foot's frame) along `up` within [least, most]: about the toe, the ankle then
// no lower than the toe's height minus `most`; about the ankle, the toe no lower than its plus `least`.
glm::quat WithRiseWithin(glm::quat foot_world, glm::vec3 toe_offset, glm::vec3 up, float least, float most) {
  const glm::vec3 v = foot_world * toe_offset;
  const float rise = glm::dot(v, up), length = glm::length(v);
  const glm::vec3 across = v - up * rise;
  const float wanted = std::clamp(std::clamp(rise, least, std::max(least, most)), -length, length);
  if (wanted == rise || glm::length(across) < 1e-3f * length) return foot_world;
  const glm::vec3 pitched = glm::normalize(across) * std::sqrt(length * length - wanted * wanted) + up * wanted;
  return glm::normalize(SwingBetween(v, pitched) * foot_world);
}

// Moves the root joint's translation by `step` in world coordinates: one constant in the frame the root
// translation is expressed in (its parent's rest frame), so the kernel does it.
void RaisePelvis(const Skeleton& target, glm::vec3 step, Retarget& retarget) {
  RootMotion& root = retarget.table.root;
  if (root.target_joint < 0) return;
  glm::quat parent_world(1, 0, 0, 0);
  for (int j = target[root.target_joint].parent; j != kNoParent; j = target[j].parent) {
    parent_world = ToGlm(retarget.target_rest_local[j]) * parent_world;
  }
  root.constant += glm::conjugate(parent_world) * step;
}

}  // namespace

ContactsPass::ContactsPass(ContactRig rig) : rig_(std::move(rig)) {
  const float leg = rig_.source_leg_length;
  const ContactSettings& s = rig_.settings;
  thresholds_ = {s.height_on * leg, s.height_off * leg, s.speed_on * leg, s.speed_off * leg};
  // The pelvis can be lowered only through a root joint both legs hang from.
  const std::vector<uint32_t>& left = rig_.legs[0].target_path;
  const std::vector<uint32_t>& right = rig_.legs[1].target_path;
  for (size_t i = 0; i < left.size() && i < right.size() && left[i] == right[i]; ++i) {
    if (static_cast<int32_t>(left[i]) == rig_.target_root_joint) root_in_path_ = static_cast<int32_t>(i);
  }
}

void ContactsPass::Reset() {
  for (FloorEstimate& floor : floors_) floor.Reset();
  for (FloorEstimate& planted : planted_heights_) planted.Reset();
  feet_ = {};
  pelvis_drop_ = 0;
  primed_ = false;
  last_time_ns_ = 0;
}

Vec3 ContactsPass::Run(std::span<const Quat> source, Vec3 source_root, int64_t time_ns, std::span<Quat> target,
                       Vec3 target_root) {
  if (source.size() != rig_.source_joint_count || target.size() != rig_.target_joint_count) return target_root;
  float dt = primed_ ? static_cast<float>(static_cast<double>(time_ns - last_time_ns_) * 1e-9) : 0.0f;
  if (dt > kMaxFrameGapSeconds) {
    Reset();
    dt = 0;
  }
  dt = std::max(dt, 0.0f);  // a frame stamped before the last (a reordered source clock) changes no state
  last_time_ns_ = time_ns;

  // The source's feet: where they are, each point's height when planted, and which points touch.
  PathPose pose;
  for (int side = 0; side < 2; ++side) {
    const LegRig& leg = rig_.legs[side];
    FootState& foot = feet_[side];
    WalkPath(leg.source_path, source, rig_.source_offsets, 0, source_root, pose);
    const glm::vec3 ankle = pose.position[leg.source_foot];
    const glm::vec3 toe = leg.source_toe >= 0 ? pose.position[leg.source_toe] : ankle;
    for (int point = 0; point < 2; ++point) {
      if (point == kToe && leg.source_toe < 0) continue;
      const glm::vec3 at = point == kAnkle ? ankle : toe;
      FloorEstimate& floor = floors_[side * 2 + point];
      const float height = glm::dot(at, rig_.source_up);
      floor.Add(height);
      if (dt <= 0) continue;
      const glm::vec3 before = point == kAnkle ? foot.source_ankle : foot.source_toe;
      bool& contact = point == kAnkle ? foot.ankle_contact : foot.toe_contact;
      contact = NextContact(contact, height - floor.floor(), glm::length(at - before) / dt, thresholds_);
      if (contact) planted_heights_[side * 2 + point].Add(height);
    }
    foot.source_ankle = ankle;
    foot.source_toe = toe;
  }
  primed_ = true;
  for (int side = 0; side < 2; ++side) PlanLeg(side, dt, target, target_root);
  // The pelvis comes down as far as a planted leg needs to reach its goal (at most kMaxPelvisDrop of
  // the leg) as soon as it needs to, and goes back up over the blend time rather than at once when a
  // contact ends.
  float needed = 0;
  if (root_in_path_ >= 0) {
    for (const LegPlan& plan : plans_) needed = std::max(needed, std::min(plan.drop, kMaxPelvisDrop * plan.full));
  }
  const float decay = rig_.settings.blend_seconds > 0 ? std::exp(-dt / static_cast<float>(rig_.settings.blend_seconds)) : 0.0f;
  pelvis_drop_ = std::max(needed, pelvis_drop_ * decay);
  if (pelvis_drop_ < 1e-6f * plans_[0].full) pelvis_drop_ = 0;
  for (int side = 0; side < 2; ++side) ReachLeg(side, pelvis_drop_, target);
  if (pelvis_drop_ <= 0) return target_root;
  // The root translation is in the root joint's parent's frame, which the legs' paths walk through.
  const glm::quat parent = root_in_path_ > 0 ? plans_[0].fk.rotation[static_cast<size_t>(root_in_path_) - 1] : glm::quat(1, 0, 0, 0);
  return target_root + glm::conjugate(parent) * (-rig_.target_up * pelvis_drop_);
}

void ContactsPass::PlanLeg(int side, float dt, std::span<const Quat> target, Vec3 target_root) {
  const LegRig& leg = rig_.legs[side];
  FootState& foot = feet_[side];
  LegPlan& plan = plans_[side];
  PathPose& fk = plan.fk;
  WalkPath(leg.target_path, target, rig_.target_offsets, rig_.target_root_joint, target_root, fk);
  const glm::vec3 up = rig_.target_up;
  const bool has_toe = leg.toe >= 0 && leg.source_toe >= 0;
  const glm::vec3 fk_ankle = fk.position[leg.foot];
  const glm::vec3 fk_toe = has_toe ? fk.position[leg.toe] : fk_ankle;

  // Plant: each point is locked where it is as its contact begins (where it was shown, if the foot
  // is still blended in). Only the horizontal is held: the height is the source's, scaled, so a foot
  // rolling on the floor rolls on the target's.
  const bool toe_contact = foot.toe_contact && has_toe;
  const bool planted = foot.ankle_contact || toe_contact;
  const bool shown = foot.weight > 0;
  if (foot.ankle_contact && !foot.ankle_locked) foot.ankle_lock = shown ? foot.ankle_out : fk_ankle;
  if (toe_contact && !foot.toe_locked) foot.toe_lock = shown ? foot.toe_out : fk_toe;
  foot.ankle_locked = foot.ankle_contact;
  foot.toe_locked = toe_contact;
  foot.ankle_lock = WithHeight(foot.ankle_lock, up, SourceHeight(side, kAnkle));
  foot.toe_lock = WithHeight(foot.toe_lock, up, SourceHeight(side, kToe));
  // The foot's last goal is kept while it lets go, so it blends out from where it was planted.
  if (planted) foot.on_toe = !foot.ankle_contact;
  foot.planted = planted;
  const float step = rig_.settings.blend_seconds > 0 ? dt / static_cast<float>(rig_.settings.blend_seconds) : 1.0f;
  foot.weight = planted ? std::min(1.0f, foot.weight + step) : std::max(0.0f, foot.weight - step);
  foot.raised = false;
  plan.active = foot.weight > 0;
  plan.foot_world = fk.rotation[leg.foot];
  plan.goal = fk_ankle;
  const glm::vec3 hip = fk.position[leg.upper];
  plan.full = glm::length(fk.position[leg.lower] - hip) + glm::length(fk_ankle - fk.position[leg.lower]);
  plan.soft = std::clamp(1.0f - glm::length(fk_ankle - hip) / plan.full, kNarrowestSoftBand, rig_.settings.soft_reach);
  plan.drop = 0;
  if (!plan.active) {
    LiftAboveFloor(side);
    return;
  }
  const float w = Smoothstep(foot.weight);
  // Across the floor a foot plants at once: its lock is where it is shown as contact begins, so there is
  // nothing to blend in, and blending in would let it slide. Letting go, and the height, are blended.
  const float held = planted ? 1.0f : w;

  // The foot keeps its FK orientation, except that with heel and toe both down it is turned about the
  // ankle so the toe lands over the toe's lock: not swivelling, and pitched by the foot's own length
  // (the toe's height then follows from the two locks, so neither point slides as heights change).
  // Where that would put the toe lower than the source's, scaled (a foot longer than the source's),
  // the ankle is lifted instead of the toe being pitched up, which would pull it off its lock.
  glm::quat foot_world = fk.rotation[leg.foot];
  float heel_lift = 0;
  if (foot.ankle_locked && foot.toe_locked) {
    const glm::vec3 v = foot_world * leg.toe_offset, between = foot.toe_lock - foot.ankle_lock;
    const glm::vec3 across = between - up * glm::dot(between, up);
    const float length = glm::length(v), apart = glm::length(across);
    if (apart > 1e-3f * length) {
      const float drop = apart < length ? std::copysign(std::sqrt(length * length - apart * apart), glm::dot(between, up)) : 0.0f;
      heel_lift = std::max(0.0f, glm::dot(between, up) - drop) * held;
      foot_world = glm::normalize(glm::slerp(glm::quat(1, 0, 0, 0), SwingBetween(v, across + up * drop), held) * foot_world);
    }
  }
  // On one point alone, the foot is pitched about it where its FK orientation would put the other below
  // the floor (on the toe, a heel lifting less on the target than the toe's height allows; on the heel,
  // a toe pointing down further).
  const FloorEstimate& ankle_height = planted_heights_[side * 2 + kAnkle];
  const FloorEstimate& toe_height = planted_heights_[side * 2 + kToe];
  constexpr float kAny = std::numeric_limits<float>::max();
  if (foot.on_toe && has_toe && ankle_height.known()) {
    const float floor = std::min(ankle_height.floor() * rig_.target_floor_scale, SourceHeight(side, kAnkle));
    const glm::quat pitched = WithRiseWithin(foot_world, leg.toe_offset, up, -kAny, glm::dot(foot.toe_lock, up) - floor);
    foot_world = glm::normalize(glm::slerp(foot_world, pitched, held));
  } else if (foot.ankle_locked && !foot.toe_locked && has_toe && toe_height.known()) {
    const float floor = std::min(toe_height.floor() * rig_.target_floor_scale, SourceHeight(side, kToe));
    foot_world = WithRiseWithin(foot_world, leg.toe_offset, up, floor - glm::dot(foot.ankle_lock, up), kAny);
  }
  const glm::vec3 planted_ankle = foot.on_toe ? foot.toe_lock - foot_world * leg.toe_offset : foot.ankle_lock + up * heel_lift;
  const glm::vec3 step_to = planted_ankle - fk_ankle, rise_to = up * glm::dot(step_to, up);
  plan.goal = fk_ankle + (step_to - rise_to) * held + rise_to * w;
  plan.foot_world = foot_world;
  plan.drop = DropToReach(hip, plan.goal, (1.0f - plan.soft) * plan.full, up);
  LiftAboveFloor(side);
}

void ContactsPass::LiftAboveFloor(int side) {
  FootState& foot = feet_[side];
  foot.lifted = false;
  const LegRig& leg = rig_.legs[side];
  LegPlan& plan = plans_[side];
  const glm::vec3 up = rig_.target_up;
  float lift = 0;
  for (int point = 0; point < 2; ++point) {
    const FloorEstimate& planted = planted_heights_[side * 2 + point];
    if (!planted.known() || (point == kToe && (leg.toe < 0 || leg.source_toe < 0))) continue;
    // A planted foot's point out of contact is where the planted one puts it; lifting it would lift that.
    if (foot.planted && !(point == kAnkle ? foot.ankle_contact : foot.toe_contact)) continue;
    const glm::vec3 at = point == kAnkle ? plan.goal : plan.goal + plan.foot_world * leg.toe_offset;
    const float floor = std::min(planted.floor() * rig_.target_floor_scale, SourceHeight(side, point));
    lift = std::max(lift, floor - glm::dot(at, up));
  }
  if (lift <= 0) return;
  plan.goal += up * lift;
  plan.active = true;
  foot.lifted = true;
}

void ContactsPass::ReachLeg(int side, float pelvis_drop, std::span<Quat> target) {
  const LegRig& leg = rig_.legs[side];
  FootState& foot = feet_[side];
  LegPlan& plan = plans_[side];
  const PathPose& fk = plan.fk;
  const glm::vec3 up = rig_.target_up;
  const bool has_toe = leg.toe >= 0 && leg.source_toe >= 0;
  if (!plan.active && pelvis_drop <= 0) {
    foot.ankle_out = fk.position[leg.foot];
    foot.toe_out = has_toe ? fk.position[leg.toe] : foot.ankle_out;
    return;
  }
  // The pelvis lowered moves the whole leg down; a foot not planted is kept where the kernel put it.
  const glm::vec3 down = up * pelvis_drop;
  const glm::vec3 hip = fk.position[leg.upper] - down;
  glm::vec3 goal = plan.goal;
  // The smooth clamp's band starts no nearer than the FK leg's own extension, so a leg the capture
  // holds straight is not bent by it. A goal still below the leg's reach (the pelvis lowered at most
  // kMaxPelvisDrop) is raised until it is in reach, rather than clamped towards the hip: the foot then
  // stays where it was planted and only floats, and floating is what the height error reports.
  const float reach = (1.0f - plan.soft) * plan.full;
  const glm::vec3 to_goal = goal - hip;
  const float below = -glm::dot(to_goal, up);
  const glm::vec3 across = to_goal + up * below;
  foot.raised = below > 0 && glm::dot(to_goal, to_goal) > reach * reach && glm::dot(across, across) < reach * reach;
  if (foot.raised) goal = hip + across - up * std::sqrt(reach * reach - glm::dot(across, across));
  const float soft = plan.soft;
  const glm::quat foot_world = plan.foot_world;
  const glm::vec3 fk_ankle = fk.position[leg.foot] - down;

  LegChain chain;
  chain.hip = hip;
  chain.knee = fk.position[leg.lower] - down;
  chain.ankle = fk_ankle;
  chain.upper_world = fk.rotation[leg.upper];
  chain.lower_world = fk.rotation[leg.lower];
  chain.bend = chain.upper_world * leg.bend_in_upper;
  const LegSolution solved = SolveTwoBoneIk(chain, goal, soft);

  // New locals down the leg: the solved world rotations on the upper leg, lower leg and foot, the
  // locals of any joints between them kept.
  glm::quat parent = leg.upper == 0 ? glm::quat(1, 0, 0, 0) : fk.rotation[leg.upper - 1];
  for (uint32_t i = leg.upper; i <= leg.foot; ++i) {
    const uint32_t j = leg.target_path[i];
    glm::quat world = parent * ToGlm(target[j]);
    if (i == leg.upper) world = solved.upper_world;
    if (i == leg.lower) world = solved.lower_world;
    if (i == leg.foot) world = foot_world;
    if (i == leg.upper || i == leg.lower || i == leg.foot) target[j] = FromGlm(glm::normalize(glm::conjugate(parent) * world));
    parent = world;
  }
  foot.ankle_out = solved.ankle;
  foot.toe_out = has_toe ? solved.ankle + foot_world * leg.toe_offset : solved.ankle;
}

Result<ContactRetarget> BuildContactRetarget(const Skeleton& source, const Skeleton& target, const JointMap& map,
                                             const RetargetOptions& options) {
  ContactRetarget out;
  if (!options.contacts) {
    Result<Retarget> plain = BuildRetarget(source, target, map, options);
    if (!plain) return plain.error();
    out.retarget = std::move(*plain);
    return out;
  }
  RetargetOptions scaled = options;
  if (!scaled.root_scale) {
    Result<double> ratio = LegLengthRatio(source, target, map);
    if (!ratio) return ratio.error();
    scaled.root_scale = *ratio;
  }
  Result<Retarget> built = BuildRetarget(source, target, map, scaled);
  if (!built) return built.error();
  Result<ContactRig> rig = BuildContactRig(source, target, map, *built, options);
  if (!rig) return rig.error();
  for (const LegRig& leg : rig->legs) {
    if (leg.target_path.size() > kMaxLegPath || leg.source_path.size() > kMaxLegPath) {
      return MakeError("contacts: a leg of '" + target.name() + "' or '" + source.name() + "' is more than " +
                       std::to_string(kMaxLegPath) + " joints from the root");
    }
  }
  RaisePelvis(target, rig->pelvis_step * rig->target_up, *built);
  out.retarget = std::move(*built);
  out.contacts = std::make_unique<ContactsPass>(std::move(*rig));
  return out;
}

}  // namespace animera::contacts
