// SPDX-License-Identifier: MIT
#include "rig/name_families.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "base/text_reader.h"
#include "io/formats.h"
#include "rig/joint_map.h"
#include "rig/system_skeletons.h"
#include "test_skeletons.h"
#include "test_support.h"

namespace animera {
namespace {

using test::BuildNamed;
using test::kBoxingToes;
using test::kCmu0101;
using test::NameAndParent;
Skeleton Build(const std::vector<NameAndParent>& joints, const std::string& name = "test") { return BuildNamed(joints, name); }

Skeleton FamilySkeleton(const NameFamily& family) {
  std::vector<Role> roles;
  return test::FamilySkeleton(family, roles);
}

Role Mirror(Role role) {
  using enum Role;
  const int r = static_cast<int>(role);
  auto in = [&](Role first, Role last) {
    return r >= static_cast<int>(first) && r <= static_cast<int>(last);
  };
  if (in(kLeftShoulder, kLeftHand) || in(kLeftUpperLeg, kLeftToes)) return static_cast<Role>(r + 4);
  if (in(kRightShoulder, kRightHand) || in(kRightUpperLeg, kRightToes)) return static_cast<Role>(r - 4);
  if (in(kLeftThumb1, kLeftLittle3)) return static_cast<Role>(r + 15);
  if (in(kRightThumb1, kRightLittle3)) return static_cast<Role>(r - 15);
  return role;
}

TEST(NormalizeJointName, HandlesNamespacesPrefixesAndSides) {
  const std::pair<const char*, const char*> cases[] = {
      {"mixamorig:LeftArm", "leftarm"},
      {"mixamorig1:Spine2", "spine2"},
      {"mixamorig_LeftHandThumb1", "lefthandthumb1"},
      {"Character1_LeftArm", "leftarm"},
      {"Character12_Hips", "hips"},
      {"|Character1_Reference|Character1_Hips", "hips"},
      {"upperarm_l", "leftupperarm"},
      {"thumb_01_r", "rightthumb01"},
      {"upperarm_twist_01_l", "leftupperarmtwist01"},
      {"J_Bip_L_UpperArm", "leftupperarm"},
      {"J_Bip_R_LowerLeg", "rightlowerleg"},
      {"J_Bip_C_Hips", "hips"},
      {"J_Sec_L_Bust1", "jseclbust1"},
      {"LThigh", "leftthigh"},
      {"RHand", "righthand"},
      {"lShin", "leftshin"},
      {"LowerBack", "lowerback"},
      {"Ribs", "ribs"},
      {"RIBS", "ribs"},
      {"Root", "root"},
      {"leftUpperArm", "leftupperarm"},
      {"rightLittleDistal", "rightlittledistal"},
      {"Left Arm", "leftarm"},
      {"left_arm", "leftarm"},
      {"LEFT_ARM", "leftarm"},
      {"HandRight", "righthand"},
      {"Upright", "upright"},
      {"hand.R", "righthand"},
      {"Hand L", "lefthand"},
      {"l_hand", "lefthand"},
      {"Bip01 L Thigh", "leftthigh"},
      {"Bip001_R_Hand", "righthand"},
      {"Bip01 Pelvis", "pelvis"},
      {"Bip01", "bip01"},
      {"DEF-upper_arm.L", "leftupperarm"},
      {"ORG-spine.001", "spine001"},
      {"LThumb", "leftthumb"},
      {"LHipJoint", "lefthipjoint"},
      {"", ""},
  };
  for (const auto& [name, expected] : cases) EXPECT_EQ(NormalizeJointName(name), expected) << name;
}

TEST(NormalizeJointName, IsIdempotent) {
  std::vector<std::string> names = {"mixamorig:LeftArm", "J_Bip_L_UpperArm", "LThigh", "hand.R", "LowerBack"};
  for (const NameFamily& family : NameFamilies()) {
    for (const FamilyJoint& row : family.joints) names.emplace_back(row.joint);
  }
  for (const std::string& name : names) {
    const std::string once = NormalizeJointName(name);
    EXPECT_EQ(NormalizeJointName(once), once) << name;
  }
}

TEST(NameFamilies, IdsAreUniqueAndFindable) {
  std::set<std::string_view> ids;
  for (const NameFamily& family : NameFamilies()) {
    EXPECT_TRUE(ids.insert(family.id).second) << family.id;
    EXPECT_EQ(FindFamily(family.id), &family);
    EXPECT_FALSE(family.description.empty()) << family.id;
  }
  std::set<std::string_view> want{"cmu", "biovision", "ipi", "humanik", "unity", "vrm1", "unreal"};
  for (const SystemSkeleton& s : SystemSkeletons()) want.insert(s.name);
  EXPECT_EQ(ids, want);
  EXPECT_EQ(FindFamily("auto"), nullptr);
  EXPECT_EQ(FindFamily("CMU"), nullptr);
}

TEST(NameFamilies, TablesHaveUniqueNamesAndRoles) {
  for (const NameFamily& family : NameFamilies()) {
    std::set<std::string> names;
    std::set<Role> primary;
    for (const FamilyJoint& row : family.joints) {
      const std::string normalized = NormalizeJointName(row.joint);
      EXPECT_FALSE(normalized.empty()) << family.id << ": " << row.joint;
      EXPECT_TRUE(names.insert(normalized).second)
          << family.id << ": " << row.joint << " normalises like another row";
      if (row.alias) {
        EXPECT_TRUE(primary.count(row.role))
            << family.id << ": alias " << row.joint << " comes before its primary row";
      } else {
        EXPECT_TRUE(primary.insert(row.role).second)
            << family.id << ": role " << RoleName(row.role) << " twice";
      }
    }
  }
}

TEST(NameFamilies, RoleSetsAreLeftRightSymmetric) {
  for (const NameFamily& family : NameFamilies()) {
    std::set<Role> roles;
    for (const FamilyJoint& row : family.joints) roles.insert(row.role);
    for (const Role role : roles) {
      EXPECT_TRUE(roles.count(Mirror(role))) << family.id << ": " << RoleName(role) << " has no mirror";
    }
  }
}

TEST(NameFamilies, EveryFamilyCoversTheBody) {
  using enum Role;
  const Role body[] = {kHips,         kSpine,        kChest,        kNeck,     kHead,
                       kLeftShoulder, kLeftUpperArm, kLeftLowerArm, kLeftHand, kLeftUpperLeg,
                       kLeftLowerLeg, kLeftFoot,     kLeftToes};
  for (const NameFamily& family : NameFamilies()) {
    for (const Role role : body) {
      if (family.id == "axis" && role == kLeftToes) continue;  // Axis Neuron's feet end in end sites
      const bool found = std::any_of(family.joints.begin(), family.joints.end(),
                                     [&](const FamilyJoint& row) { return row.role == role; });
      EXPECT_TRUE(found) << family.id << " lacks " << RoleName(role);
    }
  }
}

TEST(RoleName, IsUniqueForEveryRole) {
  std::set<std::string_view> names;
  for (int r = 0; r < static_cast<int>(Role::kCount); ++r) {
    const std::string_view name = RoleName(static_cast<Role>(r));
    EXPECT_FALSE(name.empty());
    EXPECT_TRUE(names.insert(name).second) << name;
  }
  EXPECT_EQ(RoleName(Role::kLeftUpperArm), "leftUpperArm");
  EXPECT_EQ(RoleName(Role::kRightLittle3), "rightLittle3");
}

TEST(DetectFamily, PicksEachFamilyFromItsOwnNames) {
  for (const NameFamily& family : NameFamilies()) {
    const Skeleton skeleton = FamilySkeleton(family);
    const FamilyMatch match = DetectFamily(skeleton);
    ASSERT_NE(match.family, nullptr) << family.id;
    EXPECT_EQ(match.family->id, family.id);
    EXPECT_EQ(match.matched, skeleton.size()) << family.id;
  }
}

TEST(DetectFamily, PicksCmuAndBiovisionForTheRealCaptures) {
  const FamilyMatch cmu = DetectFamily(Build(kCmu0101));
  ASSERT_NE(cmu.family, nullptr);
  EXPECT_EQ(cmu.family->id, "cmu");
  EXPECT_EQ(cmu.matched, 23u);  // all but LHipJoint, RHipJoint, LowerBack, Neck1 and the finger joints
  const FamilyMatch boxing = DetectFamily(Build(kBoxingToes));
  ASSERT_NE(boxing.family, nullptr);
  EXPECT_EQ(boxing.family->id, "biovision");
  EXPECT_EQ(boxing.matched, kBoxingToes.size());
}

TEST(DetectFamily, SeesThroughRigPrefixes) {
  const Skeleton mixamo = Build({{"mixamorig:Hips", ""},
                                 {"mixamorig:Spine", "mixamorig:Hips"},
                                 {"mixamorig:Spine1", "mixamorig:Spine"},
                                 {"mixamorig:Spine2", "mixamorig:Spine1"},
                                 {"mixamorig:Neck", "mixamorig:Spine2"},
                                 {"mixamorig:Head", "mixamorig:Neck"}});
  ASSERT_NE(DetectFamily(mixamo).family, nullptr);
  EXPECT_EQ(DetectFamily(mixamo).family->id, "humanik");

  const Skeleton vroid = Build({{"Root", ""},
                                {"J_Bip_C_Hips", "Root"},
                                {"J_Bip_C_Spine", "J_Bip_C_Hips"},
                                {"J_Bip_C_Chest", "J_Bip_C_Spine"},
                                {"J_Bip_C_UpperChest", "J_Bip_C_Chest"},
                                {"J_Bip_L_UpperLeg", "J_Bip_C_Hips"},
                                {"J_Bip_L_LowerLeg", "J_Bip_L_UpperLeg"},
                                {"J_Bip_L_Foot", "J_Bip_L_LowerLeg"},
                                {"J_Bip_L_ToeBase", "J_Bip_L_Foot"}});
  ASSERT_NE(DetectFamily(vroid).family, nullptr);
  EXPECT_EQ(DetectFamily(vroid).family->id, "unity");
  const std::vector<Role> roles = AssignRoles(vroid, *FindFamily("unity"));
  EXPECT_EQ(roles[0], Role::kCount);
  EXPECT_EQ(roles[4], Role::kUpperChest);
  EXPECT_EQ(roles[8], Role::kLeftToes);  // through the LeftToeBase alias

  const Skeleton ue5 = Build({{"root", ""},
                              {"pelvis", "root"},
                              {"spine_01", "pelvis"},
                              {"spine_02", "spine_01"},
                              {"spine_03", "spine_02"},
                              {"spine_04", "spine_03"},
                              {"spine_05", "spine_04"},
                              {"neck_01", "spine_05"},
                              {"neck_02", "neck_01"},
                              {"head", "neck_02"}});
  ASSERT_NE(DetectFamily(ue5).family, nullptr);
  EXPECT_EQ(DetectFamily(ue5).family->id, "unreal");
  EXPECT_EQ(AssignRoles(ue5, *FindFamily("unreal")),
            (std::vector<Role>{Role::kCount, Role::kHips, Role::kSpine, Role::kChest, Role::kUpperChest,
                               Role::kCount, Role::kCount, Role::kNeck, Role::kCount, Role::kHead}));
}

TEST(DetectFamily, ReturnsNullForUnknownNames) {
  const FamilyMatch match =
      DetectFamily(Build({{"Hips", ""}, {"Tail1", "Hips"}, {"Tail2", "Tail1"}, {"Head", "Hips"}}));
  EXPECT_EQ(match.family, nullptr);
  EXPECT_EQ(match.matched, 2u);  // Hips and Head match several families, which is not enough
}

TEST(AssignRoles, LeavesCmuExtrasWithoutRole) {
  const Skeleton cmu = Build(kCmu0101);
  const std::vector<Role> roles = AssignRoles(cmu, *FindFamily("cmu"));
  ASSERT_EQ(roles.size(), cmu.size());
  auto role_of = [&](const char* name) { return roles[static_cast<size_t>(cmu.Find(name))]; };
  EXPECT_EQ(role_of("Hips"), Role::kHips);
  EXPECT_EQ(role_of("LowerBack"), Role::kCount);
  EXPECT_EQ(role_of("Spine"), Role::kSpine);
  EXPECT_EQ(role_of("Spine1"), Role::kChest);
  EXPECT_EQ(role_of("Neck1"), Role::kCount);
  EXPECT_EQ(role_of("LHipJoint"), Role::kCount);
  EXPECT_EQ(role_of("LeftShoulder"), Role::kLeftShoulder);
  EXPECT_EQ(role_of("LeftArm"), Role::kLeftUpperArm);
  EXPECT_EQ(role_of("LFingers"), Role::kCount);
  EXPECT_EQ(role_of("LThumb"), Role::kLeftThumb1);
  EXPECT_EQ(role_of("RThumb"), Role::kRightThumb1);
}

TEST(AssignRoles, GivesEachRoleToOneJointPreferringThePrimaryName) {
  const NameFamily& ipi = *FindFamily("ipi");
  const Skeleton alias_only = Build({{"Hips", ""}, {"LowerSpine", "Hips"}, {"MiddleSpine", "LowerSpine"}});
  EXPECT_EQ(AssignRoles(alias_only, ipi), (std::vector<Role>{Role::kHips, Role::kSpine, Role::kChest}));
  const Skeleton both = Build({{"Hips", ""}, {"Hip", "Hips"}, {"LowerSpine", "Hip"}});
  EXPECT_EQ(AssignRoles(both, ipi), (std::vector<Role>{Role::kCount, Role::kHips, Role::kSpine}));
  // Two joints with one normalised name: the one nearer the root takes the role.
  const Skeleton twice = Build({{"Hip", ""}, {"LHand", "Hip"}, {"L_Hand", "LHand"}});
  EXPECT_EQ(AssignRoles(twice, ipi), (std::vector<Role>{Role::kHips, Role::kLeftHand, Role::kCount}));
}

// Guards the hard-coded name lists above against the files they were read from.
std::vector<std::string> JointNamesInFile(const std::string& path) {
  std::vector<std::string> names;
  Result<std::string> text = ReadFile(path);
  EXPECT_TRUE(text.ok()) << text.message();
  if (!text.ok()) return names;
  TextReader reader(*text, path, '\0');
  while (reader.NextLine() && reader.tokens()[0] != "MOTION") {
    const auto& tokens = reader.tokens();
    if ((tokens[0] == "ROOT" || tokens[0] == "JOINT") && tokens.size() == 2) names.emplace_back(tokens[1]);
  }
  return names;
}

TEST(DetectFamily, NameListsMatchTheCaptureFiles) {
  auto names_of = [](const std::vector<NameAndParent>& joints) {
    std::vector<std::string> names;
    for (const auto& joint : joints) names.push_back(joint.first);
    return names;
  };
  EXPECT_EQ(JointNamesInFile(test::Capture("01_01.bvh")), names_of(kCmu0101));
  EXPECT_EQ(JointNamesInFile(test::Capture("Boxing_Toes.bvh")), names_of(kBoxingToes));
}

}  // namespace
}  // namespace animera

namespace animera {
namespace {

// Each mocap system's skeleton is found as its own family, every row of the family names one of its
// joints, and an automatic map onto humanik gives every body role of the family a joint.
TEST(NameFamilies, EachSystemSkeletonIsItsOwnFamily) {
  const Skeleton humanik = LoadCharacter("humanik", SkeletonOnly()).value().skeleton;
  for (const SystemSkeleton& system : SystemSkeletons()) {
    const Skeleton& s = system.skeleton();
    EXPECT_EQ(s.name(), system.name);
    const FamilyMatch match = DetectFamily(s);
    ASSERT_NE(match.family, nullptr) << system.name;
    EXPECT_EQ(match.family->id, system.name);
    for (const FamilyJoint& row : system.joints) EXPECT_GE(s.Find(row.joint), 0) << system.name << ": " << row.joint;
    const JointMap map = AutoJointMap(s, humanik);
    size_t mapped = 0;
    for (int source : map.source_of_target) mapped += source >= 0 ? 1 : 0;
    EXPECT_GE(mapped, 20u) << system.name << ": " << map.description;
  }
}

}  // namespace
}  // namespace animera
