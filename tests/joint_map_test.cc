// SPDX-License-Identifier: MIT
#include "rig/joint_map.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "base/text_reader.h"
#include "rig/name_families.h"
#include "test_skeletons.h"

namespace animera {
namespace {

using test::kBoxingToes;
using test::kCmu0101;
using test::NameAndParent;
Skeleton Build(const std::vector<NameAndParent>& joints, const std::string& name) { return test::BuildNamed(joints, name); }

Skeleton Cmu() { return Build(kCmu0101, "01_01"); }
Skeleton Boxing() { return Build(kBoxingToes, "Boxing_Toes"); }
using test::FamilySkeleton;

// Target (Boxing_Toes) <- source (01_01) by role: every Boxing_Toes joint has a CMU counterpart.
const std::vector<std::pair<std::string, std::string>> kCmuToBoxing = {
    {"Hips", "Hips"},
    {"Ab", "Spine"},
    {"Chest", "Spine1"},
    {"Neck", "Neck"},
    {"Head", "Head"},
    {"LeftCollar", "LeftShoulder"},
    {"LeftShoulder", "LeftArm"},
    {"LeftElbow", "LeftForeArm"},
    {"LeftWrist", "LeftHand"},
    {"RightCollar", "RightShoulder"},
    {"RightShoulder", "RightArm"},
    {"RightElbow", "RightForeArm"},
    {"RightWrist", "RightHand"},
    {"LeftHip", "LeftUpLeg"},
    {"LeftKnee", "LeftLeg"},
    {"LeftAnkle", "LeftFoot"},
    {"LeftToes", "LeftToeBase"},
    {"RightHip", "RightUpLeg"},
    {"RightKnee", "RightLeg"},
    {"RightAnkle", "RightFoot"},
    {"RightToes", "RightToeBase"},
};

// The source joint name driving each target joint ("-" for none), for readable comparisons.
std::vector<std::pair<std::string, std::string>> Pairs(const JointMap& map, const Skeleton& source,
                                                       const Skeleton& target) {
  std::vector<std::pair<std::string, std::string>> pairs;
  EXPECT_EQ(map.source_of_target.size(), target.size());
  for (size_t t = 0; t < target.size() && t < map.source_of_target.size(); ++t) {
    const int s = map.source_of_target[t];
    pairs.emplace_back(target[t].name, s >= 0 ? source[static_cast<size_t>(s)].name : "-");
  }
  return pairs;
}

TEST(ParseJointMap, ReadsTargetSourceLines) {
  const Skeleton source = Cmu();
  const Skeleton target = Boxing();
  const char* text =
      "# CMU onto Boxing_Toes\n"
      "\n"
      "Hips = Hips\n"
      "Ab=Spine   # spacing around '=' is optional\n"
      "Chest =Spine1\n"
      "\tNeck=  Neck\r\n"
      "LeftShoulder = LeftArm\n"
      "Head = -\n";
  Result<JointMap> map = ParseJointMap(text, "walk.map", source, target);
  ASSERT_TRUE(map.ok()) << map.message();
  EXPECT_EQ(map->description, "file walk.map");
  std::vector<std::pair<std::string, std::string>> expected;
  for (const auto& [joint, parent] : kBoxingToes) expected.emplace_back(joint, "-");
  auto set = [&](const std::string& target_joint, const std::string& source_joint) {
    for (auto& pair : expected) {
      if (pair.first == target_joint) pair.second = source_joint;
    }
  };
  set("Hips", "Hips");
  set("Ab", "Spine");
  set("Chest", "Spine1");
  set("Neck", "Neck");
  set("LeftShoulder", "LeftArm");
  EXPECT_EQ(Pairs(*map, source, target), expected);
}

TEST(ParseJointMap, EmptyTextLeavesEverythingUnmapped) {
  const Skeleton target = Boxing();
  Result<JointMap> map = ParseJointMap("# nothing\n\n", "empty.map", Cmu(), target);
  ASSERT_TRUE(map.ok()) << map.message();
  EXPECT_EQ(map->source_of_target, std::vector<int>(target.size(), -1));
}

TEST(ParseJointMap, ErrorsNameFileLineAndJoint) {
  struct Case {
    const char* text;
    std::vector<std::string> expected;  // substrings of the message
  };
  const Case cases[] = {
      {"Hips = Hips\nNope = Spine\n",
       {"walk.map:2: ", "target joint 'Nope'", "target skeleton 'Boxing_Toes'"}},
      {"Hips = Hips\n\nAb = Nope\n",
       {"walk.map:3: ", "source joint 'Nope'", "'Ab'", "source skeleton '01_01'"}},
      {"Hips = Hips\nAb = Spine\n# again\nHips = LowerBack\n",
       {"walk.map:4: ", "target joint 'Hips'", "listed twice", "line 1"}},
      {"Hips = -\nHips = Hips\n", {"walk.map:2: ", "target joint 'Hips'", "listed twice"}},
      {"Hips Hips\n", {"walk.map:1: ", "expected 'target = source'", "'Hips Hips'"}},
      {"Hips = Hips\n = Spine\n", {"walk.map:2: ", "no target joint", "'= Spine'"}},
      {"Ab =\n", {"walk.map:1: ", "target joint 'Ab'", "no source joint"}},
      {"Ab = Spine Spine1\n", {"walk.map:1: ", "target joint 'Ab'", "'Spine Spine1'"}},
      {"Left Collar = LeftShoulder\n", {"walk.map:1: ", "'Left Collar'"}},
      {"Ab = = Spine\n", {"walk.map:1: ", "more than one '='"}},
  };
  for (const Case& c : cases) {
    Result<JointMap> map = ParseJointMap(c.text, "walk.map", Cmu(), Boxing());
    ASSERT_FALSE(map.ok()) << c.text;
    for (const std::string& part : c.expected) {
      EXPECT_NE(map.message().find(part), std::string::npos)
          << "'" << map.message() << "' lacks '" << part << "'";
    }
  }
}

TEST(LoadJointMap, ReadsFileAndNamesMissingPath) {
  const std::string path = (std::filesystem::temp_directory_path() / "animera_joint_map_test.map").string();
  ASSERT_TRUE(WriteFile(path, "Hips = Hips\nAb = Nope\n").ok());
  Result<JointMap> bad = LoadJointMap(path, Cmu(), Boxing());
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.message().rfind(path + ":2: ", 0), 0u) << bad.message();

  ASSERT_TRUE(WriteFile(path, "Hips = Hips\nAb = Spine\n").ok());
  Result<JointMap> good = LoadJointMap(path, Cmu(), Boxing());
  ASSERT_TRUE(good.ok()) << good.message();
  EXPECT_EQ(good->description, "file " + path);
  EXPECT_EQ(good->source_of_target[1], Cmu().Find("Spine"));
  std::filesystem::remove(path);

  Result<JointMap> missing = LoadJointMap(path, Cmu(), Boxing());
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find(path), std::string::npos) << missing.message();
}

TEST(PresetJointMap, CmuOntoBiovisionPairsTheRealCaptures) {
  const Skeleton source = Cmu();
  const Skeleton target = Boxing();
  Result<JointMap> map = PresetJointMap("cmu:biovision", source, target);
  ASSERT_TRUE(map.ok()) << map.message();
  EXPECT_EQ(Pairs(*map, source, target), kCmuToBoxing);
  EXPECT_EQ(map->description, "preset cmu:biovision, 21 of 21 target joints mapped by role");

  for (const char* detected : {"auto:auto", "", ":", "cmu", "cmu:", ":biovision", "auto:biovision"}) {
    Result<JointMap> same = PresetJointMap(detected, source, target);
    ASSERT_TRUE(same.ok()) << detected << ": " << same.message();
    EXPECT_EQ(same->source_of_target, map->source_of_target) << detected;
    EXPECT_EQ(same->description.rfind("preset cmu:biovision (", 0), 0u) << same->description;
  }
}

TEST(AutoJointMap, CmuOntoBiovisionMatchesThePreset) {
  const Skeleton source = Cmu();
  const Skeleton target = Boxing();
  const JointMap map = AutoJointMap(source, target);
  EXPECT_EQ(Pairs(map, source, target), kCmuToBoxing);
  EXPECT_EQ(map.description, "auto: cmu -> biovision, 21 by role, 0 by name, 0 of 21 target joints unmapped");
}

TEST(AutoJointMap, MatchesJointsWithoutRoleByName) {
  // CMU onto itself: roles cover 23 joints, names the other 8 (LowerBack, Neck1, LHipJoint, fingers).
  const Skeleton source = Cmu();
  const Skeleton target = Build(kCmu0101, "copy");
  const JointMap map = AutoJointMap(source, target);
  std::vector<int> identity(source.size());
  for (size_t i = 0; i < identity.size(); ++i) identity[i] = static_cast<int>(i);
  EXPECT_EQ(map.source_of_target, identity);
  EXPECT_EQ(map.description, "auto: cmu -> cmu, 23 by role, 8 by name, 0 of 31 target joints unmapped");
}

TEST(AutoJointMap, UsesEachSourceJointOnceAndNeverAgainstRoles) {
  const Skeleton source = Cmu();
  // "LeftArm" has no Biovision role and CMU's LeftArm already drives LeftShoulder; "L_Fingers" normalises
  // like CMU's LFingers, which nothing else uses, but "LFingers" below takes it first.
  std::vector<NameAndParent> joints = kBoxingToes;
  joints.emplace_back("LeftArm", "LeftWrist");
  joints.emplace_back("LFingers", "LeftWrist");
  joints.emplace_back("L_Fingers", "LeftWrist");
  const Skeleton target = Build(joints, "extended");
  const JointMap map = AutoJointMap(source, target);
  EXPECT_EQ(map.source_of_target[static_cast<size_t>(target.Find("LeftShoulder"))], source.Find("LeftArm"));
  EXPECT_EQ(map.source_of_target[static_cast<size_t>(target.Find("LeftArm"))], -1);
  EXPECT_EQ(map.source_of_target[static_cast<size_t>(target.Find("LFingers"))], source.Find("LFingers"));
  EXPECT_EQ(map.source_of_target[static_cast<size_t>(target.Find("L_Fingers"))], -1);

  // The target's LeftShoulder is an upper arm and the source has none; the source's LeftShoulder is a
  // clavicle, so the shared name must not pair them.
  const Skeleton small_cmu =
      Build({{"Hips", ""}, {"Spine", "Hips"}, {"Neck", "Spine"}, {"Head", "Neck"}, {"LeftShoulder", "Spine"}},
            "small_cmu");
  const Skeleton small_boxing = Build({{"Hips", ""},
                                       {"Ab", "Hips"},
                                       {"Chest", "Ab"},
                                       {"Neck", "Chest"},
                                       {"Head", "Neck"},
                                       {"LeftShoulder", "Chest"}},
                                      "small_boxing");
  const JointMap small = AutoJointMap(small_cmu, small_boxing);
  EXPECT_EQ(Pairs(small, small_cmu, small_boxing),
            (std::vector<std::pair<std::string, std::string>>{{"Hips", "Hips"},
                                                              {"Ab", "Spine"},
                                                              {"Chest", "-"},
                                                              {"Neck", "Neck"},
                                                              {"Head", "Head"},
                                                              {"LeftShoulder", "-"}}));
  EXPECT_EQ(small.description.rfind("auto: cmu -> biovision, 4 by role, 0 by name", 0), 0u)
      << small.description;
}

TEST(AutoJointMap, FallsBackToNamesWithoutFamilies) {
  const Skeleton source = Build({{"Root", ""}, {"Tail_L", "Root"}, {"mixamorig:Fin", "Root"}}, "fish");
  const Skeleton target =
      Build({{"root", ""}, {"Fin", "root"}, {"LTail", "root"}, {"Gill", "root"}}, "other");
  const JointMap map = AutoJointMap(source, target);
  EXPECT_EQ(map.source_of_target, (std::vector<int>{0, 2, 1, -1}));
  EXPECT_EQ(map.description, "auto: unknown -> unknown, 0 by role, 3 by name, 1 of 4 target joints unmapped");
}

TEST(PresetJointMap, MapsEveryRoleSharedByTwoFamilies) {
  for (const NameFamily& from : NameFamilies()) {
    for (const NameFamily& to : NameFamilies()) {
      std::vector<Role> source_roles, target_roles;
      const Skeleton source = FamilySkeleton(from, source_roles);
      const Skeleton target = FamilySkeleton(to, target_roles);
      const std::string preset = std::string(from.id) + ":" + std::string(to.id);
      Result<JointMap> map = PresetJointMap(preset, source, target);
      ASSERT_TRUE(map.ok()) << preset << ": " << map.message();
      ASSERT_EQ(map->source_of_target.size(), target.size());
      size_t shared = 0;
      for (size_t t = 0; t < target.size(); ++t) {
        const auto it = std::find(source_roles.begin(), source_roles.end(), target_roles[t]);
        const int expected = it == source_roles.end() ? -1 : static_cast<int>(it - source_roles.begin());
        shared += expected >= 0 ? 1 : 0;
        EXPECT_EQ(map->source_of_target[t], expected) << preset << ": " << target[t].name;
      }
      // Every family has at least the 21 body roles of Biovision, the smallest table, but for Axis
      // Neuron's, which has no toes.
      const bool toeless = from.id == "axis" || to.id == "axis";
      EXPECT_GE(shared, toeless ? 19u : 21u) << preset;
      Result<JointMap> detected = PresetJointMap("auto:auto", source, target);
      ASSERT_TRUE(detected.ok()) << preset << ": " << detected.message();
      EXPECT_EQ(detected->source_of_target, map->source_of_target) << preset;
    }
  }
}

// VRM 1.0 and Unity (or VRM 0.x) both have a "LeftThumbProximal", one joint apart: the first thumb bone
// in Unity, the second in VRM 1.0. Each rig is detected as its own family and the thumbs pair by bone.
TEST(AutoJointMap, PairsVrm1ThumbsWithUnitysByBoneNotByName) {
  const Skeleton vrm1 = Build({{"hips", ""},
                               {"spine", "hips"},
                               {"chest", "spine"},
                               {"leftUpperArm", "chest"},
                               {"leftLowerArm", "leftUpperArm"},
                               {"leftHand", "leftLowerArm"},
                               {"leftThumbMetacarpal", "leftHand"},
                               {"leftThumbProximal", "leftThumbMetacarpal"},
                               {"leftThumbDistal", "leftThumbProximal"}},
                              "vrm1");
  const Skeleton unity = Build({{"Hips", ""},
                                {"Spine", "Hips"},
                                {"Chest", "Spine"},
                                {"LeftUpperArm", "Chest"},
                                {"LeftLowerArm", "LeftUpperArm"},
                                {"LeftHand", "LeftLowerArm"},
                                {"LeftThumbProximal", "LeftHand"},
                                {"LeftThumbIntermediate", "LeftThumbProximal"},
                                {"LeftThumbDistal", "LeftThumbIntermediate"}},
                               "unity");
  ASSERT_NE(DetectFamily(vrm1).family, nullptr);
  EXPECT_EQ(DetectFamily(vrm1).family->id, "vrm1");
  ASSERT_NE(DetectFamily(unity).family, nullptr);
  EXPECT_EQ(DetectFamily(unity).family->id, "unity");
  // Joint for joint, in both directions: the two rigs list the same bones in the same order.
  const std::vector<int> same_bones = {0, 1, 2, 3, 4, 5, 6, 7, 8};
  EXPECT_EQ(AutoJointMap(vrm1, unity).source_of_target, same_bones);
  EXPECT_EQ(AutoJointMap(unity, vrm1).source_of_target, same_bones);
  // Read as the other family, the names would pair the wrong bones.
  Result<JointMap> misread = PresetJointMap("unity:unity", vrm1, unity);
  ASSERT_TRUE(misread.ok()) << misread.message();
  EXPECT_EQ(misread->source_of_target[6], 7);  // Unity's first thumb bone <- VRM 1.0's second
}

TEST(PresetJointMap, RejectsUnknownIds) {
  Result<JointMap> map = PresetJointMap("cmu:maya", Cmu(), Boxing());
  ASSERT_FALSE(map.ok());
  EXPECT_NE(map.message().find("'maya'"), std::string::npos) << map.message();
  EXPECT_NE(map.message().find("auto, cmu, biovision, ipi, humanik, unity, vrm1, unreal"), std::string::npos)
      << map.message();

  Result<JointMap> source_side = PresetJointMap("bvh", Cmu(), Boxing());
  ASSERT_FALSE(source_side.ok());
  EXPECT_NE(source_side.message().find("unknown source family 'bvh'"), std::string::npos)
      << source_side.message();

  Result<JointMap> three = PresetJointMap("cmu:biovision:unity", Cmu(), Boxing());
  ASSERT_FALSE(three.ok());
  EXPECT_NE(three.message().find("SOURCE:TARGET"), std::string::npos) << three.message();
}

TEST(PresetJointMap, RejectsSkeletonsThatDoNotMatchTheirFamily) {
  // Boxing_Toes shares only "Head" with the Unreal names.
  Result<JointMap> wrong = PresetJointMap("cmu:unreal", Cmu(), Boxing());
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.message().find("target skeleton 'Boxing_Toes' does not match family 'unreal'"),
            std::string::npos)
      << wrong.message();

  const Skeleton fish = Build({{"Root", ""}, {"Tail", "Root"}, {"Fin", "Root"}}, "fish");
  Result<JointMap> wrong_source = PresetJointMap("humanik:biovision", fish, Boxing());
  ASSERT_FALSE(wrong_source.ok());
  EXPECT_NE(wrong_source.message().find("source skeleton 'fish' does not match family 'humanik'"),
            std::string::npos)
      << wrong_source.message();
  Result<JointMap> undetected = PresetJointMap("cmu:auto", Cmu(), fish);
  ASSERT_FALSE(undetected.ok());
  EXPECT_NE(undetected.message().find("target skeleton 'fish' matches no naming family"), std::string::npos)
      << undetected.message();
}

TEST(FormatJointMap, RoundTripsThroughParse) {
  const Skeleton source = Cmu();
  const Skeleton target = Boxing();
  JointMap map = AutoJointMap(source, target);
  map.source_of_target[static_cast<size_t>(target.Find("LeftToes"))] = -1;
  map.source_of_target[static_cast<size_t>(target.Find("Chest"))] = source.Find("LowerBack");
  map.description += "\nwith a second line";

  const std::string text = FormatJointMap(map, source, target);
  EXPECT_EQ(text.rfind("# ", 0), 0u);
  EXPECT_NE(text.find("\nLeftToes      = -\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nLeftShoulder  = LeftArm\n"), std::string::npos) << text;
  EXPECT_NE(text.find("# made by: auto: cmu -> biovision"), std::string::npos) << text;

  Result<JointMap> parsed = ParseJointMap(text, "formatted.map", source, target);
  ASSERT_TRUE(parsed.ok()) << parsed.message() << "\n" << text;
  EXPECT_EQ(parsed->source_of_target, map.source_of_target);
}

}  // namespace
}  // namespace animera
