// SPDX-License-Identifier: MIT
//
// VRM 0.x and 1.0 characters: the two files tools/make_test_vrm.py made from the avatar, and skinless
// humanoids written here (gltf_reader.h).
#include "gltf_reader.h"

namespace animera {
namespace {

using namespace gltf_test;

// ---------------------------------------------------------------------------------------------------
// VRM: the two files tools/make_test_vrm.py made from the avatar.

// The humanoid map of a VRM file, read here: bone name -> node.
std::map<std::string, int> HumanBones(const TestModel& model, int version) {
  std::map<std::string, int> bones;
  if (version == 0) {
    for (const Json& b : model.json["extensions"]["VRM"]["humanoid"]["humanBones"].items)
      bones[b["bone"].text] = b["node"].Int();
  } else {
    for (const auto& [bone, entry] : model.json["extensions"]["VRMC_vrm"]["humanoid"]["humanBones"].members)
      bones[bone] = entry["node"].Int();
  }
  return bones;
}

TEST(Vrm, RolesComeFromTheHumanoidMap) {
  for (const int version : {0, 1}) {
    const Result<CharacterFile> file = LoadCharacter(Vrm(version));
    ASSERT_TRUE(file.ok()) << file.message();
    const Skeleton& s = file->skeleton;
    EXPECT_EQ(file->format, "gltf");
    ASSERT_EQ(s.size(), 17u);
    ASSERT_EQ(s.roles().size(), s.size());
    const TestModel model = TestModel::Load(Vrm(version));
    const std::map<std::string, int> bones = HumanBones(model, version);
    EXPECT_EQ(bones.size(), 15u);
    const NameFamily& family = *FindFamily(version == 0 ? "unity" : "vrm1");
    size_t with_role = 0;
    for (size_t j = 0; j < s.size(); ++j) {
      const int node = model.FindNode(s[j].name);
      const auto it = std::find_if(bones.begin(), bones.end(), [&](const auto& b) { return b.second == node; });
      if (it == bones.end()) {
        EXPECT_EQ(s.roles()[j], Role::kCount) << s[j].name;
        continue;
      }
      EXPECT_EQ(s.roles()[j], RoleOfName(family, it->first)) << s[j].name;
      ++with_role;
    }
    EXPECT_EQ(with_role, 15u);
    // By hand, from the avatar's bone names.
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Corpse"))], Role::kHips);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("CorpseToNeck"))], Role::kSpine);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Neck"))], Role::kHead);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Arm1.L"))], Role::kLeftUpperArm);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Arm2.R"))], Role::kRightLowerArm);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Leg2.L"))], Role::kLeftLowerLeg);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Foot.R"))], Role::kRightFoot);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Corpse_L"))], Role::kCount);
    EXPECT_EQ(s.name(), version == 0 ? "castle-game-engine avatar (VRM 0.x test file)"
                                     : "castle-game-engine avatar (VRM 1.0 test file)");
    EXPECT_EQ(file->clips, (std::vector<std::string>{"bored", "crouch", "idle", "run", "walk"}));
  }
}

// VRM 0.x faces -Z: the file turns the avatar 180 degrees, so its left arm is on -X, and the axes say
// so; VRM 1.0 faces +Z like glTF.
TEST(Vrm, ZeroXFacesMinusZAndOneZeroPlusZ) {
  for (const int version : {0, 1}) {
    const Result<CharacterFile> file = LoadCharacter(Vrm(version), SkeletonOnly());
    ASSERT_TRUE(file.ok()) << file.message();
    const Skeleton& s = file->skeleton;
    EXPECT_EQ(s.axes(),
              (AxisConvention{Axis::kPosY, version == 0 ? Axis::kNegZ : Axis::kPosZ, Handedness::kRight, 1.0}));
    const RestPose rest = ComputeRestPose(s);
    const double left_x = rest.world_position[static_cast<size_t>(s.Find("Arm2.L"))].x;
    EXPECT_NEAR(left_x, version == 0 ? -0.4942 : 0.4942, 1e-3);
    // The same character either way: the rest positions differ by the turn about Y.
    const Result<CharacterFile> avatar = LoadCharacter(kAvatar, SkeletonOnly());
    ASSERT_TRUE(avatar.ok());
    const RestPose original = ComputeRestPose(avatar->skeleton);
    for (size_t j = 0; j < s.size(); ++j) {
      const glm::dvec3 p = original.world_position[static_cast<size_t>(avatar->skeleton.Find(s[j].name))];
      const glm::dvec3 expected = version == 0 ? glm::dvec3(-p.x, p.y, -p.z) : p;
      EXPECT_LT(glm::length(rest.world_position[j] - expected), 1e-5) << s[j].name;
    }
  }
}

TEST(Vrm, AutoJointMapUsesTheFilesRoles) {
  const Result<CharacterFile> cmu = LoadCharacter(test::Capture("01_01.bvh"), SkeletonOnly());
  ASSERT_TRUE(cmu.ok()) << cmu.message();
  for (const int version : {0, 1}) {
    const Result<CharacterFile> vrm = LoadCharacter(Vrm(version), SkeletonOnly());
    ASSERT_TRUE(vrm.ok()) << vrm.message();
    const JointMap map = AutoJointMap(cmu->skeleton, vrm->skeleton);
    EXPECT_TRUE(Contains(map.description, "roles from the file")) << map.description;
    const auto source_of = [&](const char* target) {
      const int s = map.source_of_target[static_cast<size_t>(vrm->skeleton.Find(target))];
      return s < 0 ? std::string("-") : cmu->skeleton[static_cast<size_t>(s)].name;
    };
    EXPECT_EQ(source_of("Corpse"), "Hips");
    EXPECT_EQ(source_of("CorpseToNeck"), "Spine");
    EXPECT_EQ(source_of("Neck"), "Head");
    EXPECT_EQ(source_of("CorpseToArm.L"), "LeftShoulder");
    EXPECT_EQ(source_of("Arm1.L"), "LeftArm");
    EXPECT_EQ(source_of("Arm2.L"), "LeftForeArm");
    EXPECT_EQ(source_of("Leg1.R"), "RightUpLeg");
    EXPECT_EQ(source_of("Leg2.R"), "RightLeg");
    EXPECT_EQ(source_of("Foot.R"), "RightFoot");
    EXPECT_EQ(source_of("Corpse_L"), "-");  // no role, and no CMU joint of that name
  }
}

// Small VRM files: a humanoid bone on a node outside the skin is warned about, bones without a Role
// (eyes, jaw) take none, VRM 1.0's thumb names are its own, and of several skins the one holding the
// hips is the body.
// A VRM animation (.vrma, VRMC_vrm_animation) and a VRM 1.0 file without a skinned mesh have a humanoid map
// and no skin: the humanoid bones are the joints, in the nodes' pose, and the clip plays on them.
std::string SkinlessHumanoid(const std::string& extension, const std::string& meta) {
  GltfWriter w;
  const int times = w.Add({0, 1}, "SCALAR");
  const float h = static_cast<float>(std::sqrt(0.5));
  const int turn = w.Add({0, 0, 0, 1, h, 0, 0, h}, "VEC4");  // none, then 90 degrees about X
  const int lift = w.Add({0, 1, 0, 0, 1.1f, 0}, "VEC3");
  const std::string nodes = R"({"name":"Hips","translation":[0,1,0],"children":[1]},)"
                            R"({"name":"Spine","translation":[0,0.2,0],"children":[2]},)"
                            R"({"name":"Neck","translation":[0,0.3,0],"children":[3]},)"
                            R"({"name":"Head","translation":[0,0.1,0]})";
  const std::string animation =
      R"({"name":"nod","channels":[{"sampler":0,"target":{"node":1,"path":"rotation"}},)"
      R"({"sampler":1,"target":{"node":0,"path":"translation"}}],"samplers":[{"input":)" + std::to_string(times) +
      R"(,"output":)" + std::to_string(turn) + R"(},{"input":)" + std::to_string(times) + R"(,"output":)" +
      std::to_string(lift) + "}]}";
  const std::string humanoid =
      R"("humanoid":{"humanBones":{"hips":{"node":0},"spine":{"node":1},"head":{"node":3}}})";
  return WriteGlb(w.Json(nodes, "", animation,
                         R"(,"extensionsUsed":[")" + extension + R"("],"extensions":{")" + extension +
                             R"(":{"specVersion":"1.0",)" + meta + humanoid + "}}"),
                  std::nullopt);
}

TEST(Vrm, AVrmAnimationWithoutASkinIsItsHumanoidAndPlays) {
  const Result<CharacterFile> file = ParseCharacter(SkinlessHumanoid("VRMC_vrm_animation", ""), "nod.vrma");
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->format, "gltf");
  const Skeleton& skeleton = file->skeleton;
  ASSERT_EQ(skeleton.size(), 3u);  // Neck, no humanoid bone, folds into Head
  EXPECT_EQ(skeleton[0].name, "Hips");
  EXPECT_EQ(skeleton[1].name, "Spine");
  EXPECT_EQ(skeleton[2].name, "Head");
  EXPECT_NEAR(skeleton[2].offset.y, 0.4, 1e-6);
  const NameFamily& vrm1 = *FindFamily("vrm1");
  ASSERT_EQ(skeleton.roles().size(), 3u);
  EXPECT_EQ(skeleton.roles()[0], RoleOfName(vrm1, "hips"));
  EXPECT_EQ(skeleton.roles()[1], RoleOfName(vrm1, "spine"));
  EXPECT_EQ(skeleton.roles()[2], RoleOfName(vrm1, "head"));
  EXPECT_EQ(skeleton.name(), "nod");  // no title: the file's stem
  EXPECT_TRUE(Contains(AllWarnings(*file), "nod.vrma: has no skin; the joints are its VRM humanoid's 3 bones"));
  ASSERT_TRUE(file->motion);
  const Motion& motion = *file->motion;
  ASSERT_EQ(motion.frame_count(), 31u);  // keys a second apart: sampled at 30 Hz
  const double half = std::sqrt(0.5);
  EXPECT_TRUE(test::RotationNear(motion.Frame(30)[1], Quat{static_cast<float>(half), 0, 0, static_cast<float>(half)}, 1e-6));
  const double quarter = std::sin(3.14159265358979323846 / 8);
  EXPECT_TRUE(test::RotationNear(motion.Frame(15)[1],
                                 Quat{static_cast<float>(quarter), 0, 0, static_cast<float>(std::cos(3.14159265358979323846 / 8))}, 1e-6));
  EXPECT_NEAR(motion.root_positions[30].y, 1.1, 1e-6);
  EXPECT_TRUE(test::RotationNear(motion.Frame(30)[0], Quat{}, 1e-9));
}

TEST(Vrm, AVrmOneFileWithoutASkinIsItsHumanoid) {
  const Result<CharacterFile> file =
      ParseCharacter(SkinlessHumanoid("VRMC_vrm", R"("meta":{"name":"Tiny"},)"), "tiny.vrm", SkeletonOnly());
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->skeleton.size(), 3u);
  EXPECT_EQ(file->skeleton.name(), "Tiny");
  EXPECT_EQ(file->skeleton.roles()[0], RoleOfName(*FindFamily("vrm1"), "hips"));
  // A plain glTF without a skin is still no character.
  const Result<CharacterFile> plain = Parse(GltfWriter().Json(R"({"name":"a"})", ""));
  ASSERT_FALSE(plain.ok());
  EXPECT_TRUE(Contains(plain.message(), "has no skin"));
}

TEST(Vrm, HumanoidMapEdgeCases) {
  const std::string nodes =
      R"({"name":"pelvis","children":[1,4]},{"name":"thumb1","children":[2]},{"name":"thumb2","children":[3]},)"
      R"({"name":"eye"},{"name":"jaw"},{"name":"hair"})";
  const std::string skins = R"({"name":"hair","joints":[5]},{"name":"body","joints":[0,1,2,4]})";
  {
    const std::string vrm0 =
        R"(,"extensions":{"VRM":{"meta":{"title":"zero"},"humanoid":{"humanBones":[)"
        R"({"bone":"hips","node":0},{"bone":"leftThumbProximal","node":1},{"bone":"leftThumbIntermediate","node":2},)"
        R"({"bone":"leftEye","node":3},{"bone":"jaw","node":4},{"bone":"hips","node":4},{"bone":"spine","node":99},)"
        R"({"node":1}]}}})";
    const Result<CharacterFile> file = Parse(GltfWriter().Json(nodes, skins, "", vrm0));
    ASSERT_TRUE(file.ok()) << file.message();
    const Skeleton& s = file->skeleton;
    ASSERT_EQ(s.size(), 4u);  // the body skin: pelvis, thumb1, thumb2, jaw
    EXPECT_EQ(s.name(), "zero");
    EXPECT_EQ(s.axes().forward, Axis::kNegZ);
    EXPECT_EQ(s.roles(), (std::vector<Role>{Role::kHips, Role::kLeftThumb1, Role::kLeftThumb2, Role::kCount}));
    const std::string warnings = AllWarnings(*file);
    EXPECT_TRUE(Contains(
        warnings, "VRM humanoid bones that are not joints of skin 'body' have no role: 'leftEye' (node 3 'eye')"))
        << warnings;
    EXPECT_TRUE(Contains(warnings, "VRM humanoid bone 'hips' (node 4 'jaw') repeats a bone or a node")) << warnings;
    EXPECT_TRUE(Contains(warnings, "humanBones[6] 'spine': node 99 is not a node of this file")) << warnings;
    EXPECT_TRUE(Contains(warnings, "humanBones[7]: has no bone name")) << warnings;
  }
  {
    const std::string vrm1 =
        R"(,"extensions":{"VRMC_vrm":{"specVersion":"1.0","humanoid":{"humanBones":{)"
        R"("hips":{"node":0},"leftThumbMetacarpal":{"node":1},"leftThumbProximal":{"node":2},"jaw":{"node":4}}}}})";
    const Result<CharacterFile> file = Parse(GltfWriter().Json(nodes, skins, "", vrm1));
    ASSERT_TRUE(file.ok()) << file.message();
    const Skeleton& s = file->skeleton;
    EXPECT_EQ(s.axes().forward, Axis::kPosZ);
    EXPECT_EQ(s.roles(), (std::vector<Role>{Role::kHips, Role::kLeftThumb1, Role::kLeftThumb2, Role::kCount}));
    EXPECT_EQ(s.name(), "body");  // no meta name: the skin's
  }
  {
    const std::string broken = R"(,"extensions":{"VRM":{"humanoid":{"humanBones":{"hips":0}}}})";
    const Result<CharacterFile> file = Parse(GltfWriter().Json(nodes, R"({"joints":[0,1]})", "", broken));
    ASSERT_TRUE(file.ok()) << file.message();
    EXPECT_EQ(file->skeleton.roles(), (std::vector<Role>{Role::kCount, Role::kCount}));
    EXPECT_TRUE(Contains(AllWarnings(*file), "VRM.humanoid.humanBones is not an array; no humanoid roles"))
        << AllWarnings(*file);
  }
}

}  // namespace
}  // namespace animera
