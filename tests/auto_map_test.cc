// SPDX-License-Identifier: MIT
//
// The automatic joint map on rigs that are not tidy humanoids: limbs hanging from control bones, only a
// few joints with a role, the hierarchy shuffled. Every map it makes must be one the retarget builder
// accepts, and every pair it leaves out to get there must be named in its description.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "io/formats.h"
#include "random_rig.h"
#include "rig/hierarchy_fit.h"
#include "rig/joint_map.h"
#include "rig/name_families.h"
#include "rig/retarget_builder.h"
#include "test_skeletons.h"

namespace animera {
namespace {

using test::NameAndParent;

// castle-game-engine's knight.gltf, joint for joint: its arms hang from "torso_ctrl", beside the spine,
// so a spine pair and an arm pair cannot both stay.
const std::vector<NameAndParent> kKnight = {
    {"global", ""}, {"knee_pole_l", "global"}, {"knee_pole_r", "global"}, {"foot_ctrl_l", "global"},
    {"ball_ctrl_l", "foot_ctrl_l"}, {"ankle_l", "ball_ctrl_l"}, {"toe_ctrl_l", "foot_ctrl_l"},
    {"foot_ctrl_r", "global"}, {"ball_ctrl_r", "foot_ctrl_r"}, {"ankle_r", "ball_ctrl_r"},
    {"toe_ctrl_r", "foot_ctrl_r"}, {"body_ctrl", "global"}, {"spine_1", "body_ctrl"}, {"spine_2", "spine_1"},
    {"spine_3", "spine_2"}, {"neck", "spine_3"}, {"skull", "neck"}, {"pelvis", "body_ctrl"},
    {"thigh_r", "pelvis"}, {"shin_r", "thigh_r"}, {"foot_r", "shin_r"}, {"toes_r", "foot_r"},
    {"thigh_l", "pelvis"}, {"shin_l", "thigh_l"}, {"foot_l", "shin_l"}, {"toes_l", "foot_l"},
    {"sword_casing", "pelvis"}, {"torso_ctrl", "body_ctrl"}, {"arm_pole_l", "torso_ctrl"},
    {"arm_pole_r", "torso_ctrl"}, {"hand_ctrl_l", "torso_ctrl"}, {"thumb_l", "hand_ctrl_l"},
    {"hand_ik_l", "hand_ctrl_l"}, {"finger_ctrl_l", "hand_ctrl_l"}, {"finger_ik_l", "finger_ctrl_l"},
    {"shield", "hand_ctrl_l"}, {"hand_ctrl_r", "torso_ctrl"}, {"thumb_r", "hand_ctrl_r"},
    {"hand_ik_r", "hand_ctrl_r"}, {"finger_ctrl_r", "hand_ctrl_r"}, {"finger_ik_r", "finger_ctrl_r"},
    {"sword", "hand_ctrl_r"}, {"upper_arm_l", "torso_ctrl"}, {"lower_arm_l", "upper_arm_l"},
    {"palm_l", "lower_arm_l"}, {"fingers_l", "palm_l"}, {"upper_arm_r", "torso_ctrl"},
    {"lower_arm_r", "upper_arm_r"}, {"palm_r", "lower_arm_r"}, {"fingers_r", "palm_r"},
};

Skeleton Builtin(const std::string& name) {
  Result<CharacterFile> file = LoadCharacter(name, SkeletonOnly());
  EXPECT_TRUE(file.ok()) << file.message();
  return file.ok() ? std::move(file->skeleton) : Skeleton();
}

bool Contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// The automatic map from source onto target builds; its failure message otherwise.
std::string BuildsAutomatically(const Skeleton& source, const Skeleton& target) {
  const JointMap map = AutoJointMap(source, target);
  Result<Retarget> rig = BuildRetarget(source, target, map);
  return rig.ok() ? std::string() : rig.message() + " (map: " + map.description + ")";
}

TEST(AutoJointMap, LeavesOutTheFewestPairsForArmsBesideTheSpine) {
  const Skeleton knight = test::BuildNamed(kKnight, "knight");
  const Skeleton humanik = Builtin("humanik");
  const JointMap map = AutoJointMap(knight, humanik);
  const Result<Retarget> rig = BuildRetarget(knight, humanik, map);
  ASSERT_TRUE(rig.ok()) << BuildsAutomatically(knight, humanik);
  EXPECT_TRUE(Contains(rig->coverage.Format(),
                       "  'Spine2' <- 'spine_2' left out: 'spine_2' is not above 'upper_arm_l', which its descendant "
                       "'LeftArm' <- 'upper_arm_l' reads\n"))
      << rig->coverage.Format();
  // Keeping Spine1 <- spine_1 and Spine2 <- spine_2 would cost both arms; the two spine pairs go instead.
  const auto source_of = [&](const char* target_joint) {
    const int s = map.source_of_target[static_cast<size_t>(humanik.Find(target_joint))];
    return s < 0 ? std::string("-") : knight[static_cast<size_t>(s)].name;
  };
  EXPECT_EQ(source_of("LeftArm"), "upper_arm_l");
  EXPECT_EQ(source_of("RightForeArm"), "lower_arm_r");
  EXPECT_EQ(source_of("Neck"), "neck");
  EXPECT_EQ(source_of("LeftFoot"), "foot_l");
  EXPECT_EQ(source_of("Spine1"), "-");
  EXPECT_EQ(source_of("Spine2"), "-");
  // The pelvis plays the hips (rig/leg_roles.h: the joint above both legs), but the spine is not below it.
  EXPECT_TRUE(Contains(map.description, "3 left out to follow both hierarchies ('Hips', 'Spine1', 'Spine2')")) << map.description;
  // And the reverse: the humanik's arms below its spine cannot drive the knight's spine and arms both.
  EXPECT_EQ(BuildsAutomatically(humanik, knight), "");
}

TEST(AutoJointMap, OntoEveryBuiltInCharacterBuildsForRandomHumanoidRigs) {
  // Humanoid-like rigs: a naming family's skeleton, with joints moved under other joints (control bones,
  // limbs hung from the wrong place), extra joints inserted and names from other families mixed in.
  std::mt19937 rng(23);
  const auto chance = [&](double p) { return std::uniform_real_distribution<double>(0, 1)(rng) < p; };
  const auto families = NameFamilies();
  std::vector<std::pair<std::string, Skeleton>> characters;
  for (const std::string& name : BuiltinCharacterNames()) characters.emplace_back(name, Builtin(name));
  size_t left_out = 0, builds = 0, preset_builds = 0;
  for (int trial = 0; trial < 60; ++trial) {
    std::vector<Role> roles;
    const NameFamily& family = families[std::uniform_int_distribution<size_t>(0, families.size() - 1)(rng)];
    const Skeleton tidy = test::FamilySkeleton(family, roles);
    SkeletonBuilder builder("random " + std::string(family.id));
    std::vector<std::string> names;    // every joint so far, control joints too
    std::vector<std::string> renamed;  // per joint of the tidy skeleton, its name here
    const auto any_earlier = [&] { return names[std::uniform_int_distribution<size_t>(0, names.size() - 1)(rng)]; };
    const auto offset = [&] {
      std::uniform_real_distribution<float> u(-20, 20);
      return Vec3(u(rng), u(rng), u(rng));
    };
    for (size_t i = 0; i < tidy.size(); ++i) {
      std::string parent = tidy[i].parent == kNoParent ? "" : renamed[static_cast<size_t>(tidy[i].parent)];
      if (!names.empty() && chance(0.15)) parent = any_earlier();
      if (!names.empty() && chance(0.15)) {
        const std::string control = "ctrl_" + std::to_string(i);
        builder.Add(control, chance(0.5) ? parent : any_earlier(), offset());
        names.push_back(control);
        parent = control;
      }
      std::string name = tidy[i].name;
      const NameFamily& other = families[std::uniform_int_distribution<size_t>(0, families.size() - 1)(rng)];
      for (const FamilyJoint& row : other.joints) {
        if (chance(0.1) && row.role == roles[i] && tidy.Find(row.joint) < 0 &&
            std::find(names.begin(), names.end(), row.joint) == names.end()) {
          name = std::string(row.joint);
        }
      }
      names.push_back(name);
      renamed.push_back(name);
      builder.Add(name, parent, offset());
    }
    Result<Skeleton> built = builder.Build();
    ASSERT_TRUE(built.ok()) << built.message();
    const Skeleton rig = std::move(built).value();
    for (const auto& [name, character] : characters) {
      for (const bool onto : {true, false}) {
        const Skeleton& source = onto ? rig : character;
        const Skeleton& target = onto ? character : rig;
        // Presets pair by role alone and are fitted the same way (a side matching no family is refused).
        if (const Result<JointMap> preset = PresetJointMap("auto:auto", source, target); preset.ok()) {
          const Result<Retarget> from_preset = BuildRetarget(source, target, *preset);
          ASSERT_TRUE(from_preset.ok()) << from_preset.message() << " (" << preset->description << "), trial " << trial;
          ++preset_builds;
        }
        ASSERT_EQ(BuildsAutomatically(source, target), "")
            << "trial " << trial << ", " << source.name() << " onto " << target.name();
        ++builds;
        if (Contains(AutoJointMap(source, target).description, "left out")) ++left_out;
      }
    }
  }
  // The shuffles must have broken hierarchies often enough for the fit to have mattered.
  EXPECT_GT(left_out, builds / 5) << left_out << " of " << builds;
  EXPECT_GT(preset_builds, builds / 2) << preset_builds << " of " << builds;
}

// Whether every kept pair's nearest kept ancestor reads a source ancestor (or the same joint) of its own.
bool FollowsBothHierarchies(const Skeleton& source, const Skeleton& target, const std::vector<int>& m) {
  for (size_t j = 0; j < target.size(); ++j) {
    if (m[j] < 0) continue;
    int a = target[j].parent;
    while (a != kNoParent && m[a] < 0) a = target[a].parent;
    if (a == kNoParent) continue;
    int s = m[j];
    while (s != kNoParent && s != m[a]) s = source[s].parent;
    if (s == kNoParent) return false;
  }
  return true;
}

TEST(FitToHierarchies, KeepsAsManyPairsAsAnExhaustiveSearch) {
  std::mt19937 rng(12);
  size_t fitted = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Skeleton source = test::RandomSkeleton(rng, std::uniform_int_distribution<size_t>(1, 9)(rng), false, "s");
    const Skeleton target = test::RandomSkeleton(rng, std::uniform_int_distribution<size_t>(1, 11)(rng), false, "t");
    std::vector<int> m(target.size());
    for (int& s : m) s = std::uniform_int_distribution<int>(-1, static_cast<int>(source.size()) - 1)(rng);
    size_t best = 0;
    std::vector<size_t> mapped;
    for (size_t j = 0; j < m.size(); ++j) {
      if (m[j] >= 0) mapped.push_back(j);
    }
    for (uint32_t subset = 0; subset < (1u << mapped.size()); ++subset) {
      std::vector<int> kept(m.size(), -1);
      for (size_t i = 0; i < mapped.size(); ++i) {
        if (subset & (1u << i)) kept[mapped[i]] = m[mapped[i]];
      }
      if (FollowsBothHierarchies(source, target, kept)) best = std::max<size_t>(best, std::popcount(subset));
    }
    std::vector<int> fit = m;
    const std::vector<LeftOutPair> left_out = FitToHierarchies(source, target, fit);
    ASSERT_TRUE(FollowsBothHierarchies(source, target, fit)) << "trial " << trial;
    size_t kept = 0;
    for (size_t j = 0; j < m.size(); ++j) {
      ASSERT_TRUE(fit[j] == m[j] || fit[j] == -1) << "trial " << trial;
      kept += fit[j] >= 0;
    }
    ASSERT_EQ(kept, best) << "trial " << trial;
    ASSERT_EQ(left_out.size(), mapped.size() - kept) << "trial " << trial;
    for (const LeftOutPair& pair : left_out) {
      EXPECT_EQ(fit[pair.target], -1);
      EXPECT_EQ(pair.source, m[pair.target]);
      EXPECT_EQ(pair.line.rfind("'" + target[pair.target].name + "' <- '" + source[pair.source].name + "' left out: ", 0), 0u)
          << pair.line;
      EXPECT_FALSE(Contains(pair.line, "conflicts with the pairs kept around it")) << pair.line;  // a named witness
    }
    if (!left_out.empty()) ++fitted;
  }
  EXPECT_GT(fitted, 100u);
}

TEST(FitToHierarchies, OnATieKeepsTheJointNearerTheRoot) {
  // Target chain t0 -> t1 on two sibling source joints: one of them must go.
  const Skeleton source = test::BuildNamed({{"s0", ""}, {"s1", "s0"}, {"s2", "s0"}}, "source");
  const Skeleton target = test::BuildNamed({{"t0", ""}, {"t1", "t0"}}, "target");
  std::vector<int> m = {1, 2};
  const std::vector<LeftOutPair> left_out = FitToHierarchies(source, target, m);
  EXPECT_EQ(m, (std::vector<int>{1, -1}));
  ASSERT_EQ(left_out.size(), 1u);
  EXPECT_EQ(left_out[0].line, "'t1' <- 's2' left out: its ancestor 't0' <- 's1' reads a joint that is not above 's2' in the source");
}

TEST(FitToHierarchies, FitsChainsTooLongToSearchExhaustively) {
  // 3000 target joints in one chain, each on a random joint of a small source tree: past the exact
  // search's memory bound, so they are fitted root first; the result must still follow both.
  std::mt19937 rng(4);
  const Skeleton source = test::RandomSkeleton(rng, 30, false, "s");
  SkeletonBuilder chain("chain");
  for (int i = 0; i < 3000; ++i) {
    Joint joint;
    joint.name = "t" + std::to_string(i);
    joint.parent = i - 1;
    chain.Add(std::move(joint));
  }
  const Skeleton target = std::move(chain.Build().value());
  std::vector<int> m(target.size());
  for (int& s : m) s = std::uniform_int_distribution<int>(0, 29)(rng);
  const std::vector<LeftOutPair> left_out = FitToHierarchies(source, target, m);
  EXPECT_TRUE(FollowsBothHierarchies(source, target, m));
  EXPECT_GT(left_out.size(), 0u);
  EXPECT_GE(m[0], 0);  // the root is kept: nothing above it to conflict with
}

TEST(AutoJointMap, EveryBuiltInCharacterOntoEveryOtherBuilds) {
  for (const std::string& from : BuiltinCharacterNames()) {
    for (const std::string& to : BuiltinCharacterNames()) {
      EXPECT_EQ(BuildsAutomatically(Builtin(from), Builtin(to)), "") << from << " onto " << to;
    }
  }
}

// castle-game-engine-doc's characters (Debian's castle-game-engine-doc; tools/setup.sh installs it).
constexpr const char* kKnightFile =
    "/usr/share/doc/castle-game-engine-doc/examples/fps_game/data/knight_creature/knight.gltf";
constexpr const char* kAvatarFile = "/usr/share/doc/castle-game-engine-doc/examples/fps_game/data/avatar/avatar.gltf";

TEST(AutoJointMap, RealGltfCharactersOntoEveryBuiltInCharacterBuild) {
  for (const char* path : {kKnightFile, kAvatarFile}) {
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " is missing: install castle-game-engine-doc";
    const Skeleton file = Builtin(path);
    for (const std::string& name : BuiltinCharacterNames()) {
      const Skeleton character = Builtin(name);
      EXPECT_EQ(BuildsAutomatically(file, character), "") << path << " onto " << name;
      EXPECT_EQ(BuildsAutomatically(character, file), "") << name << " onto " << path;
    }
  }
  // The avatar's legs are found by their words (Leg1.L, Leg2.L, Foot.L; rig/leg_roles.h) and the joint
  // above both plays the hips, so the hips are the topmost mapped joint and the root scale is the ratio
  // of the hips' heights above the feet, not of how far the pairs spread (18.4, CMU's height in its own
  // units over the avatar's in metres: the avatar's legs are short for its height).
  const Skeleton avatar = Builtin(kAvatarFile), cmu = Builtin("cmu");
  const JointMap map = AutoJointMap(avatar, cmu);
  EXPECT_EQ(map.source_of_target[static_cast<size_t>(cmu.Find("Hips"))], avatar.Find("Corpse"));
  Result<Retarget> rig = BuildRetarget(avatar, cmu, map);
  ASSERT_TRUE(rig.ok()) << rig.message();
  EXPECT_GT(rig->root_scale, 9.0);  // 10.7
  EXPECT_LT(rig->root_scale, 12.5);
}

}  // namespace
}  // namespace animera
