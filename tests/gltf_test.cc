// SPDX-License-Identifier: MIT
//
// glTF 2.0 characters through the registry, against the independent reader of gltf_reader.h: recognition,
// castle-game-engine's fps_game avatar (its nodes' pose is not its bind pose), assimp-testmodels'
// simple_skin. The other glTF and VRM tests: gltf_synthetic_test.cc, gltf_vrm_test.cc,
// gltf_retarget_test.cc, gltf_broken_test.cc.
#include "gltf_reader.h"

namespace animera {
namespace {

using namespace gltf_test;

// ---------------------------------------------------------------------------------------------------
// Recognition.

TEST(GltfRecognise, GlbMagicAndJsonWithAnAsset) {
  EXPECT_TRUE(IsGltf(std::string("glTF\x02\0\0\0", 8)));
  EXPECT_TRUE(IsGltf("{\"asset\":{\"version\":\"2.0\"}}"));
  EXPECT_TRUE(IsGltf("\xEF\xBB\xBF\n  { \"scene\": 0, \"asset\" : {} }"));
  EXPECT_FALSE(IsGltf("HIERARCHY\nROOT Hips"));
  EXPECT_FALSE(IsGltf("{\"name\": \"asset\"}"));
  EXPECT_FALSE(IsGltf("[1, 2]"));
  // The registry goes by content: a .vrm holding JSON is still read as glTF.
  const Result<CharacterFile> file = ParseCharacter(ReadBytes(kAvatar), "renamed.vrm", SkeletonOnly());
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->format, "gltf");
}

// ---------------------------------------------------------------------------------------------------
// castle-game-engine's avatar.

const std::vector<std::string> kAvatarJoints = {
    "Corpse",   "CorpseToNeck", "Neck",   "CorpseToArm.L", "Arm1.L",   "Arm2.L", "CorpseToArm.R", "Arm1.R", "Arm2.R",
    "Corpse_L", "Leg1.L",       "Leg2.L", "Foot.L",        "Corpse_R", "Leg1.R", "Leg2.R",        "Foot.R"};

TEST(GltfAvatar, JointsNamesParentsFirstAndAxes) {
  const Result<CharacterFile> file = LoadCharacter(kAvatar);
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  EXPECT_EQ(file->format, "gltf");
  ASSERT_EQ(s.size(), 17u);
  const TestModel model = TestModel::Load(kAvatar);
  for (size_t i = 0; i < s.size(); ++i) {
    EXPECT_EQ(s[i].name, kAvatarJoints[i]);
    if (i == 0) {
      EXPECT_EQ(s[i].parent, kNoParent);
      continue;
    }
    ASSERT_LT(s[i].parent, static_cast<int>(i)) << s[i].name;  // parents first
    // The parent is the node's parent in the file (every parent node of a joint here is a joint).
    EXPECT_EQ(s[static_cast<size_t>(s[i].parent)].name,
              model.Node(model.Parent(model.FindNode(s[i].name)))["name"].text);
  }
  EXPECT_EQ(s.axes(), (AxisConvention{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 1.0}));
  EXPECT_TRUE(s.roles().empty());   // plain glTF declares no humanoid roles
  EXPECT_EQ(s.name(), "Armature");  // the skin's name
}

// The rest pose is the bind pose: world positions and rotations are those of IBM^-1, computed here.
TEST(GltfAvatar, RestPoseIsTheBindPose) {
  const Result<CharacterFile> file = LoadCharacter(kAvatar, SkeletonOnly());
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  const TestModel model = TestModel::Load(kAvatar);
  const RestPose rest = ComputeRestPose(s);
  const Json& joints = model.json["skins"][0]["joints"];
  size_t checked = 0;
  for (size_t k = 0; k < joints.size(); ++k) {
    const std::string name = model.Node(joints[k].Int())["name"].text;
    const int j = s.Find(name);
    ASSERT_GE(j, 0) << name;
    const glm::dmat4 bind = glm::inverse(model.InverseBind(0, static_cast<int>(k)));
    const glm::dvec3 p = rest.world_position[static_cast<size_t>(j)];
    EXPECT_NEAR(p.x, bind[3][0], 1e-5) << name;
    EXPECT_NEAR(p.y, bind[3][1], 1e-5) << name;
    EXPECT_NEAR(p.z, bind[3][2], 1e-5) << name;
    EXPECT_TRUE(test::RotationNear(rest.world_rotation[static_cast<size_t>(j)], RotationOf(bind), 1e-5)) << name;
    ++checked;
  }
  EXPECT_EQ(checked, 17u);
  // Not the nodes' pose: the left forearm's node pose is turned 131 degrees from its bind pose.
  const int forearm = s.Find("Arm2.L");
  EXPECT_GT(AngleBetween(rest.world_rotation[static_cast<size_t>(forearm)],
                         RotationOf(model.World(model.FindNode("Arm2.L")))),
            2.2);
}

TEST(GltfAvatar, BindPoseWarningNamesTheJointsThatDifferAndByHowMuch) {
  const Result<CharacterFile> file = LoadCharacter(kAvatar, SkeletonOnly());
  ASSERT_TRUE(file.ok()) << file.message();
  const std::string warnings = AllWarnings(*file);
  ASSERT_TRUE(Contains(warnings, "the nodes' pose is not the bind pose")) << warnings;
  EXPECT_TRUE(Contains(warnings, kAvatar)) << warnings;
  const TestModel model = TestModel::Load(kAvatar);
  const Json& joints = model.json["skins"][0]["joints"];
  size_t named = 0;
  for (size_t k = 0; k < joints.size(); ++k) {
    const int node = joints[k].Int();
    const std::string name = model.Node(node)["name"].text;
    const double world = AngleBetween(RotationOf(glm::inverse(model.InverseBind(0, static_cast<int>(k)))),
                                      RotationOf(model.World(node)));
    if (world > 1.0 / 57.3) {
      EXPECT_TRUE(Contains(warnings, "'" + name + "' ")) << name << " differs by " << world * 57.3 << " degrees:\n"
                                                         << warnings;
      ++named;
    } else if (world < 1e-3 / 57.3) {
      EXPECT_FALSE(Contains(warnings, "'" + name + "' ")) << name;
    }
  }
  EXPECT_EQ(named, 10u);  // both arms' and both legs' bones and the feet below them
  // The largest, by hand from the file: the left forearm, 58.6 degrees from its parent's frame and 131 in the world.
  EXPECT_TRUE(Contains(warnings, "'Arm2.L' 58.6 deg (131.0 deg in the world)")) << warnings;
}

TEST(GltfAvatar, ClipsAreTheAnimationsInFileOrder) {
  const Result<CharacterFile> file = LoadCharacter(kAvatar, SkeletonOnly());
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->clips, (std::vector<std::string>{"bored", "crouch", "idle", "run", "walk"}));
  EXPECT_FALSE(file->motion.has_value());
  LoadOptions options;
  options.clip = "walk";
  const Result<CharacterFile> walk = LoadCharacter(kAvatar, options);
  ASSERT_TRUE(walk.ok()) << walk.message();
  ASSERT_TRUE(walk->motion.has_value());
  options.clip = "dance";
  const Result<CharacterFile> none = LoadCharacter(kAvatar, options);
  ASSERT_FALSE(none.ok());
  EXPECT_TRUE(Contains(none.message(), "no clip named 'dance'")) << none.message();
  EXPECT_TRUE(Contains(none.message(), "bored, crouch, idle, run, walk")) << none.message();
}

// Each clip's keys are 0.04 s apart (Blender at 25 frames per second, from frame 1): the clip is
// sampled at 25 Hz from its first key, so frame k is key k, and a frame's local rotation is the
// animated node rotation itself, whatever the rest (bind) pose is.
TEST(GltfAvatar, FramesAtKeysAreTheAnimatedNodeValues) {
  const TestModel model = TestModel::Load(kAvatar);
  for (size_t a = 0; a < model.json["animations"].size(); ++a) {
    const Json& animation = model.json["animations"][a];
    LoadOptions options;
    options.clip = animation["name"].text;
    const Result<CharacterFile> file = LoadCharacter(kAvatar, options);
    ASSERT_TRUE(file.ok()) << file.message();
    const Motion& motion = *file->motion;
    const Skeleton& s = file->skeleton;
    EXPECT_NEAR(motion.frame_time, 0.04, 1e-12) << options.clip;
    size_t checked = 0;
    for (const Json& channel : animation["channels"].items) {
      const Json& sampler = animation["samplers"][static_cast<size_t>(channel["sampler"].Int())];
      const std::string name = model.Node(channel["target"]["node"].Int())["name"].text;
      const std::string path = channel["target"]["path"].text;
      const std::vector<double> times = model.Floats(sampler["input"].Int());
      const std::vector<double> values = model.Floats(sampler["output"].Int());
      ASSERT_EQ(motion.frame_count(), times.size()) << options.clip;
      const int j = s.Find(name);
      ASSERT_GE(j, 0);
      for (size_t k = 0; k < times.size(); ++k) {
        if (path == "rotation") {
          const glm::dquat key(values[4 * k + 3], values[4 * k], values[4 * k + 1], values[4 * k + 2]);
          // The root's parent node (Armature) is the identity, so the root's local rotation is its key too.
          EXPECT_TRUE(test::RotationNear(ToGlmD(motion.Frame(k)[static_cast<size_t>(j)]), key, 1e-6))
              << options.clip << " " << name << " key " << k;
          ++checked;
        } else if (path == "translation" && j == 0) {
          EXPECT_NEAR(motion.root_positions[k].x, values[3 * k], 1e-6);
          EXPECT_NEAR(motion.root_positions[k].y, values[3 * k + 1], 1e-6);
          EXPECT_NEAR(motion.root_positions[k].z, values[3 * k + 2], 1e-6);
        }
      }
    }
    EXPECT_EQ(checked, 17u * motion.frame_count()) << options.clip;
  }
}

// A frame played on the skeleton puts every joint where a glTF player puts its node: world rotations
// and positions from the file's nodes with the keys applied, computed here.
TEST(GltfAvatar, FramesPoseTheJointsAsTheFileDoes) {
  const TestModel model = TestModel::Load(kAvatar);
  LoadOptions options;
  options.clip = "run";
  const Result<CharacterFile> file = LoadCharacter(kAvatar, options);
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  const Motion& motion = *file->motion;
  const Json& animation = model.json["animations"][3];
  ASSERT_EQ(animation["name"].text, "run");
  double worst_rotation = 0, worst_position = 0;
  for (size_t k = 0; k < motion.frame_count(); k += 3) {
    std::map<int, glm::dvec3> t;
    std::map<int, glm::dquat> r;
    for (const Json& channel : animation["channels"].items) {
      const Json& sampler = animation["samplers"][static_cast<size_t>(channel["sampler"].Int())];
      const std::vector<double> v = model.Floats(sampler["output"].Int());
      const int node = channel["target"]["node"].Int();
      if (channel["target"]["path"].text == "rotation")
        r[node] = glm::dquat(v[4 * k + 3], v[4 * k], v[4 * k + 1], v[4 * k + 2]);
      if (channel["target"]["path"].text == "translation") t[node] = glm::dvec3(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
    }
    const auto world = [&](int node) {
      glm::dmat4 m(1.0);
      for (int n = node; n != -1; n = model.Parent(n)) {
        m = model.Local(n, t.count(n) ? &t[n] : nullptr, r.count(n) ? &r[n] : nullptr) * m;
      }
      return m;
    };
    const std::vector<glm::dquat> local = test::ToDouble(motion.Frame(k));
    const std::vector<glm::dmat3> rotations = test::WorldRotations(s, local);
    const std::vector<glm::dvec3> positions = test::WorldPositions(s, local, glm::dvec3(motion.root_positions[k]));
    for (size_t j = 0; j < s.size(); ++j) {
      const glm::dmat4 expected = world(model.FindNode(s[j].name));
      worst_rotation = std::max(worst_rotation, AngleBetween(glm::quat_cast(rotations[j]), RotationOf(expected)));
      worst_position = std::max(worst_position, glm::length(positions[j] - glm::dvec3(expected[3])));
    }
  }
  EXPECT_LT(worst_rotation, 1e-5) << "radians";
  EXPECT_LT(worst_position, 1e-5) << "metres";
}

// ---------------------------------------------------------------------------------------------------
// assimp-testmodels' simple_skin: two joints under the skinned mesh's node, one rotation channel.

TEST(GltfSimpleSkin, LoadsWithItsAnimationSampled) {
  const std::string path = std::string(kAssimpGltf) + "/simple_skin/simple_skin.gltf";
  const Result<CharacterFile> file = LoadCharacter(path);
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].name, "node 1");  // unnamed nodes
  EXPECT_EQ(s[1].name, "node 2");
  EXPECT_EQ(s[1].parent, 0);
  EXPECT_EQ(file->clips, (std::vector<std::string>{"animation 0"}));
  // Its inverse bind matrices put both joints half a unit along +X of where its nodes are (the mesh
  // spans x 0..1 and the nodes stand at x = 0): the rest pose is the bind pose, and it says so.
  const TestModel model = TestModel::Load(path);
  const RestPose rest = ComputeRestPose(s);
  for (int k = 0; k < 2; ++k) {
    const glm::dmat4 bind = glm::inverse(model.InverseBind(0, k));
    EXPECT_NEAR(rest.world_position[static_cast<size_t>(k)].x, bind[3][0], 1e-6);
    EXPECT_NEAR(rest.world_position[static_cast<size_t>(k)].y, bind[3][1], 1e-6);
  }
  EXPECT_NEAR(rest.world_position[0].x, 0.5, 1e-6);
  EXPECT_TRUE(Contains(AllWarnings(*file), "the two poses place joints up to 0.5 apart ('node 1')"))
      << AllWarnings(*file);

  // Keys 0.5 s apart (2 Hz, too sparse to be a frame rate): sampled at 30 Hz, so key m is frame 15 m.
  const Motion& motion = *file->motion;
  EXPECT_NEAR(motion.frame_time, 1.0 / 30.0, 1e-12);
  const Json& sampler = model.json["animations"][0]["samplers"][0];
  const std::vector<double> times = model.Floats(sampler["input"].Int());
  const std::vector<double> keys = model.Floats(sampler["output"].Int());
  ASSERT_EQ(times.size(), 12u);
  EXPECT_EQ(motion.frame_count(), 166u);  // 0 .. 5.5 s
  for (size_t m = 0; m < times.size(); ++m) {
    EXPECT_NEAR(times[m], 0.5 * static_cast<double>(m), 1e-6);
    // The file's keys are written to three decimals, so not quite unit: a player normalises them.
    const glm::dquat key = glm::normalize(glm::dquat(keys[4 * m + 3], keys[4 * m], keys[4 * m + 1], keys[4 * m + 2]));
    EXPECT_TRUE(test::RotationNear(ToGlmD(motion.Frame(15 * m)[1]), key, 1e-6)) << "key " << m;
    // The unanimated root keeps its node's translation (0, 1, 0), not its bind position.
    EXPECT_NEAR(motion.root_positions[15 * m].x, 0.0, 1e-6);
    EXPECT_NEAR(motion.root_positions[15 * m].y, 1.0, 1e-6);
    EXPECT_TRUE(test::RotationNear(ToGlmD(motion.Frame(15 * m)[0]), glm::dquat(1, 0, 0, 0), 1e-6));
    if (m + 1 < times.size()) {
      // Between keys, LINEAR is a slerp: a third of the way at frame 15 m + 5.
      const glm::dquat next =
          glm::normalize(glm::dquat(keys[4 * m + 7], keys[4 * m + 4], keys[4 * m + 5], keys[4 * m + 6]));
      EXPECT_TRUE(test::RotationNear(ToGlmD(motion.Frame(15 * m + 5)[1]), glm::slerp(key, next, 1.0 / 3.0), 1e-5))
          << "key " << m;
    }
  }
  // By hand: key 3 (1.5 s) is (0 0 0.707 0.707), 90 degrees about Z; key 9 (4.5 s) the same the other way.
  EXPECT_TRUE(test::RotationNear(ToGlmD(motion.Frame(45)[1]), AxisAngle(90, {0, 0, 1}), 1e-6));
  EXPECT_TRUE(test::RotationNear(ToGlmD(motion.Frame(135)[1]), AxisAngle(-90, {0, 0, 1}), 1e-6));
}

}  // namespace
}  // namespace animera
