// SPDX-License-Identifier: MIT
//
// Leg roles found by their words on skeletons no naming family covers, named as castle-game-engine's
// avatar and knight name theirs: the roles, the control bones beside the legs left alone, the
// automatic map pairing the legs, and contacts building on them (the knight's root motion above both
// its pelvis and its spine, so its legs walk and can be lowered).
#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include "contacts/contact_clip.h"
#include "contacts/contacts_pass.h"
#include "io/bvh.h"
#include "io/formats.h"
#include "rig/joint_map.h"
#include "rig/leg_roles.h"
#include "test_support.h"

namespace animera {
namespace {

// The avatar's joints and hierarchy, with offsets of a standing figure (metres, y up).
Skeleton Avatar() {
  SkeletonBuilder b("avatar");
  b.Add("Corpse", "", {0, 1.0f, 0});
  b.Add("CorpseToNeck", "Corpse", {0, 0.4f, 0});
  b.Add("Neck", "CorpseToNeck", {0, 0.1f, 0});
  for (const char* side : {"L", "R"}) {
    const float x = side[0] == 'L' ? 1.0f : -1.0f;
    const std::string s = side;
    b.Add("CorpseToArm." + s, "Corpse", {0.15f * x, 0.35f, 0});
    b.Add("Arm1." + s, "CorpseToArm." + s, {0.1f * x, 0, 0});
    b.Add("Arm2." + s, "Arm1." + s, {0.3f * x, 0, 0});
    b.Add("Corpse_" + s, "Corpse", {0.1f * x, -0.05f, 0});
    b.Add("Leg1." + s, "Corpse_" + s, {0, -0.02f, 0});
    b.Add("Leg2." + s, "Leg1." + s, {0, -0.45f, 0.01f});
    b.Add("Foot." + s, "Leg2." + s, {0, -0.43f, -0.01f});
  }
  return std::move(b.Build().value());
}

// The knight's: foot and knee controls under the root beside the legs, the legs under the pelvis.
Skeleton Knight() {
  SkeletonBuilder b("knight");
  b.Add("global", "", {0, 0, 0});
  for (const char* s : {"l", "r"}) b.Add(std::string("knee_pole_") + s, "global", {0, 0.5f, 0.5f});
  for (const char* side : {"l", "r"}) {
    const std::string s = side;
    b.Add("foot_ctrl_" + s, "global", {0, 0, 0});
    b.Add("ball_ctrl_" + s, "foot_ctrl_" + s, {0, 0.02f, 0.1f});
    b.Add("ankle_" + s, "ball_ctrl_" + s, {0, 0.06f, -0.1f});
    b.Add("toe_ctrl_" + s, "foot_ctrl_" + s, {0, 0, 0.15f});
  }
  b.Add("body_ctrl", "global", {0, 1.0f, 0});
  b.Add("spine_1", "body_ctrl", {0, 0.1f, 0});
  b.Add("neck", "spine_1", {0, 0.4f, 0});
  b.Add("pelvis", "body_ctrl", {0, 0, 0});
  for (const char* side : {"r", "l"}) {
    const float x = side[0] == 'l' ? 1.0f : -1.0f;
    const std::string s = side;
    b.Add("thigh_" + s, "pelvis", {0.1f * x, -0.05f, 0});
    b.Add("shin_" + s, "thigh_" + s, {0, -0.45f, 0.01f});
    b.Add("foot_" + s, "shin_" + s, {0, -0.42f, -0.01f});
    b.Add("toes_" + s, "foot_" + s, {0, -0.06f, 0.14f});
  }
  return std::move(b.Build().value());
}

std::vector<Role> Found(const Skeleton& s) {
  std::vector<Role> roles(s.size(), Role::kCount);
  AddLegRolesByName(s, roles);
  return roles;
}

Role RoleOf(const Skeleton& s, const std::vector<Role>& roles, std::string_view name) {
  const int j = s.Find(name);
  EXPECT_GE(j, 0) << name;
  return j >= 0 ? roles[j] : Role::kCount;
}

TEST(LegRoles, FindsTheAvatarsLegsNamedLeg1Leg2Foot) {
  const Skeleton s = Avatar();
  const std::vector<Role> roles = Found(s);
  EXPECT_EQ(RoleOf(s, roles, "Leg1.L"), Role::kLeftUpperLeg);
  EXPECT_EQ(RoleOf(s, roles, "Leg2.L"), Role::kLeftLowerLeg);
  EXPECT_EQ(RoleOf(s, roles, "Foot.L"), Role::kLeftFoot);
  EXPECT_EQ(RoleOf(s, roles, "Leg1.R"), Role::kRightUpperLeg);
  EXPECT_EQ(RoleOf(s, roles, "Leg2.R"), Role::kRightLowerLeg);
  EXPECT_EQ(RoleOf(s, roles, "Foot.R"), Role::kRightFoot);
  EXPECT_EQ(RoleOf(s, roles, "Corpse"), Role::kHips);  // the nearest joint above both legs
  EXPECT_EQ(RoleOf(s, roles, "Corpse_L"), Role::kCount);
  EXPECT_EQ(RoleOf(s, roles, "Arm1.L"), Role::kCount);
}

TEST(LegRoles, FindsTheKnightsLegsAndLeavesItsFootControlsAlone) {
  const Skeleton s = Knight();
  const std::vector<Role> roles = Found(s);
  EXPECT_EQ(RoleOf(s, roles, "thigh_l"), Role::kLeftUpperLeg);
  EXPECT_EQ(RoleOf(s, roles, "shin_l"), Role::kLeftLowerLeg);
  EXPECT_EQ(RoleOf(s, roles, "foot_l"), Role::kLeftFoot);
  EXPECT_EQ(RoleOf(s, roles, "toes_l"), Role::kLeftToes);
  EXPECT_EQ(RoleOf(s, roles, "thigh_r"), Role::kRightUpperLeg);
  EXPECT_EQ(RoleOf(s, roles, "shin_r"), Role::kRightLowerLeg);
  EXPECT_EQ(RoleOf(s, roles, "foot_r"), Role::kRightFoot);
  EXPECT_EQ(RoleOf(s, roles, "toes_r"), Role::kRightToes);
  EXPECT_EQ(RoleOf(s, roles, "pelvis"), Role::kHips);
  for (const char* control : {"ankle_l", "foot_ctrl_l", "ball_ctrl_l", "toe_ctrl_r", "knee_pole_l"}) {
    EXPECT_EQ(RoleOf(s, roles, control), Role::kCount) << control;
  }
}

TEST(LegRoles, KeepsRolesAlreadyGivenAndGivesNoRoleTwice) {
  const Skeleton s = Knight();
  std::vector<Role> roles(s.size(), Role::kCount);
  roles[s.Find("foot_ctrl_l")] = Role::kLeftFoot;  // as a file or family might have it
  roles[s.Find("shin_r")] = Role::kRightLowerLeg;
  AddLegRolesByName(s, roles);
  EXPECT_EQ(RoleOf(s, roles, "foot_ctrl_l"), Role::kLeftFoot);
  EXPECT_EQ(RoleOf(s, roles, "foot_l"), Role::kCount);
  EXPECT_EQ(RoleOf(s, roles, "shin_r"), Role::kRightLowerLeg);
  EXPECT_EQ(RoleOf(s, roles, "thigh_l"), Role::kLeftUpperLeg);
  for (size_t r = 0; r < static_cast<size_t>(Role::kCount); ++r) {
    EXPECT_LE(std::count(roles.begin(), roles.end(), static_cast<Role>(r)), 1) << RoleName(static_cast<Role>(r));
  }
}

TEST(LegRoles, AnUnrelatedSkeletonGetsNoLegRoles) {
  SkeletonBuilder b("tail");
  b.Add("root", "", {0, 0, 0});
  b.Add("Leg.L", "root", {0, -1, 0});  // a lower leg with no upper leg or foot: no chain
  b.Add("Tail1", "root", {0, 0, -1});
  const Skeleton s = std::move(b.Build().value());
  const std::vector<Role> roles = Found(s);
  EXPECT_EQ(std::count(roles.begin(), roles.end(), Role::kCount), static_cast<long>(s.size()));
}

TEST(LegRoles, TheAutomaticMapPairsTheLegsAndContactsBuildOnThem) {
  const Skeleton humanik = std::move(LoadCharacter(test::BuiltinCharacter("humanik.skel"), SkeletonOnly()).value().skeleton);
  RetargetOptions on;
  on.contacts = true;
  for (const Skeleton& target : {Avatar(), Knight()}) {
    const JointMap map = AutoJointMap(humanik, target);
    const int upper = target.Find(target.name() == "avatar" ? "Leg1.L" : "thigh_l");
    const int foot = target.Find(target.name() == "avatar" ? "Foot.R" : "foot_r");
    ASSERT_GE(map.source_of_target[upper], 0) << target.name();
    EXPECT_EQ(humanik[map.source_of_target[upper]].name, "LeftUpLeg");
    ASSERT_GE(map.source_of_target[foot], 0) << target.name();
    EXPECT_EQ(humanik[map.source_of_target[foot]].name, "RightFoot");
    Result<contacts::ContactRetarget> built = contacts::BuildContactRetarget(humanik, target, map, on);
    ASSERT_TRUE(built.ok()) << target.name() << ": " << built.message();
    EXPECT_NE(built->contacts, nullptr);
  }
}

// The world position of joint `j` of `s` in frame `f` of `m`.
glm::vec3 WorldPosition(const Skeleton& s, const Motion& m, size_t f, int j) {
  glm::vec3 position(0.0f);
  for (int k = j; k != kNoParent; k = s[k].parent) {
    const glm::vec3 offset = static_cast<size_t>(k) == m.translated_joint ? glm::vec3(m.root_positions[f]) : glm::vec3(s[k].offset);
    glm::quat above(1, 0, 0, 0);
    for (int p = s[k].parent; p != kNoParent; p = s[p].parent) above = ToGlm(m.Frame(f)[p]) * above;
    position += above * offset;
  }
  return position;
}

// The knight's pelvis (the legs) and spine_1 hang beside each other from body_ctrl, which nothing maps:
// the root motion goes to body_ctrl, above both, so the legs walk with the capture's hips and contacts
// can lower them (on spine_1 the legs stood at rest while the body walked away).
TEST(LegRoles, TheKnightsRootMotionMovesItsLegsAndContactsLowerThem) {
  const BvhFile capture = LoadBvh(test::Capture("01_01.bvh")).value();
  const Skeleton knight = Knight();
  const JointMap map = AutoJointMap(capture.skeleton, knight);
  RetargetOptions on;
  on.contacts = true;
  contacts::ContactRetarget built = contacts::BuildContactRetarget(capture.skeleton, knight, map, on).value();
  EXPECT_EQ(built.retarget.table.root.target_joint, knight.Find("body_ctrl"));
  EXPECT_EQ(built.retarget.root_source, capture.skeleton.Find("Hips"));
  const Motion copied = RetargetClip(built.retarget, capture.motion);
  const Motion planted = contacts::RetargetClipWithContacts(built.retarget, built.contacts.get(), capture.motion);
  // The capture's hips cross the floor; the knight's thigh goes as far, scaled.
  const size_t last = copied.frame_count() - 1;
  glm::vec3 hips = capture.motion.root_positions[last] - capture.motion.root_positions[0];
  glm::vec3 thigh = WorldPosition(knight, copied, last, knight.Find("thigh_l")) - WorldPosition(knight, copied, 0, knight.Find("thigh_l"));
  hips.y = thigh.y = 0;
  const float expected = glm::length(hips) * static_cast<float>(built.retarget.root_scale);
  EXPECT_GT(expected, 1.0f);  // metres: 01_01 walks about
  EXPECT_NEAR(glm::length(thigh), expected, 0.1f * expected);
  size_t lowered = 0;
  for (size_t f = 0; f < copied.frame_count(); ++f) lowered += planted.root_positions[f].y < copied.root_positions[f].y;
  EXPECT_GT(lowered, copied.frame_count() / 20);  // planted legs out of reach bring the pelvis down
}

}  // namespace
}  // namespace animera
