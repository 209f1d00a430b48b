// SPDX-License-Identifier: MIT
//
// glTF files written here (gltf_reader.h), one rule of the loader each: joint order, folded nodes, roots,
// names, scale, sampling, frame rate, skins and clips.
#include "gltf_reader.h"

namespace animera {
namespace {

using namespace gltf_test;

// ---------------------------------------------------------------------------------------------------
// Small files written here, one rule each.

TEST(GltfSynthetic, JointListOrderIsMadeParentsFirst) {
  GltfWriter w;
  const std::string nodes =
      R"({"name":"hip","children":[1],"translation":[0,1,0]},{"name":"knee","children":[2],"translation":[0,-0.5,0]},)"
      R"({"name":"foot","translation":[0,-0.5,0]})";
  const Result<CharacterFile> file = Parse(w.Json(nodes, R"({"joints":[2,0,1]})"));
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].name, "hip");
  EXPECT_EQ(s[1].name, "knee");
  EXPECT_EQ(s[2].name, "foot");
  EXPECT_EQ(s[2].parent, 1);
  EXPECT_TRUE(Contains(AllWarnings(*file), "has no inverseBindMatrices; the rest pose is the nodes' pose"));
  EXPECT_NEAR(s[1].offset.y, -0.5f, 1e-6f);
}

// A node between two joints that is not one: its transform folds into the child's rest transform,
// and, animated, into the child's frames.
TEST(GltfSynthetic, NodesBetweenJointsFoldIntoTheChild) {
  GltfWriter w;
  const glm::dquat turn = AxisAngle(90, {0, 0, 1});
  const int times = w.Add({0.0f, 1.0f}, "SCALAR");
  const glm::dquat half = AxisAngle(45, {0, 0, 1});
  const int values = w.Add({0, 0, 0, 1, static_cast<float>(half.x), static_cast<float>(half.y),
                            static_cast<float>(half.z), static_cast<float>(half.w)},
                           "VEC4");
  const std::string nodes =
      R"({"name":"a","children":[1]},{"name":"between","children":[2],"translation":[0,1,0],"rotation":[0,0,)" +
      std::to_string(turn.z) + "," + std::to_string(turn.w) + R"(]},{"name":"b","translation":[0,1,0]})";
  const std::string animation =
      R"({"channels":[{"sampler":0,"target":{"node":1,"path":"rotation"}}],"samplers":[{"input":)" +
      std::to_string(times) + R"(,"output":)" + std::to_string(values) + "}]}";
  const Result<CharacterFile> file = Parse(w.Json(nodes, R"({"joints":[0,2]})", animation));
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[1].name, "b");
  EXPECT_EQ(s[1].parent, 0);
  // b sits one up from `between`, which is turned 90 degrees about Z: at (-1, 1, 0), turned 90 degrees.
  EXPECT_NEAR(s[1].offset.x, -1.0f, 1e-6f);
  EXPECT_NEAR(s[1].offset.y, 1.0f, 1e-6f);
  EXPECT_TRUE(test::RotationNear(s[1].rest_rotation, FromGlm(turn), 1e-6));
  // Keys 1 s apart: 30 Hz, 31 frames; `between` turns from 0 to 45 degrees, and b with it.
  const Motion& motion = *file->motion;
  ASSERT_EQ(motion.frame_count(), 31u);
  EXPECT_TRUE(test::RotationNear(ToGlmD(motion.Frame(0)[1]), glm::dquat(1, 0, 0, 0), 1e-6));
  EXPECT_TRUE(test::RotationNear(ToGlmD(motion.Frame(30)[1]), half, 1e-6));
  EXPECT_TRUE(test::RotationNear(ToGlmD(motion.Frame(15)[1]), AxisAngle(22.5, {0, 0, 1}), 1e-6));
}

TEST(GltfSynthetic, SeveralRootsGetTheirLowestCommonAncestor) {
  GltfWriter w;
  const std::string nodes = R"({"name":"top","children":[1]},{"name":"pelvis","children":[2,3],"translation":[0,1,0]},)"
                            R"({"name":"left","translation":[0.1,0,0]},{"name":"right","translation":[-0.1,0,0]})";
  const Result<CharacterFile> file = Parse(w.Json(nodes, R"({"joints":[2,3]})"));
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].name, "pelvis");
  EXPECT_EQ(s[1].parent, 0);
  EXPECT_EQ(s[2].parent, 0);
  EXPECT_NEAR(s[0].offset.y, 1.0f, 1e-6f);
  EXPECT_TRUE(Contains(AllWarnings(*file), "node 1 'pelvis', their lowest common ancestor, is added"))
      << AllWarnings(*file);
}

TEST(GltfSynthetic, RootsInSeparateTreesGetARootAtTheOrigin) {
  GltfWriter w;
  const Result<CharacterFile> file =
      Parse(w.Json(R"({"name":"a","translation":[1,0,0]},{"name":"b","translation":[-1,0,0]})", R"({"joints":[1,0]})"));
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].name, "root");
  EXPECT_EQ(s[1].name, "a");
  EXPECT_EQ(s[2].name, "b");
  EXPECT_NEAR(s[1].offset.x, 1.0f, 1e-6f);
  EXPECT_TRUE(Contains(AllWarnings(*file), "a root joint 'root' at the scene origin is added")) << AllWarnings(*file);
}

TEST(GltfSynthetic, UnnamedAndRepeatedNamesAreMadeUnique) {
  GltfWriter w;
  const Result<CharacterFile> file =
      Parse(w.Json(R"({"children":[1,2]},{"name":"x"},{"name":"x"})", R"({"joints":[0,1,2]})"));
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].name, "node 0");
  EXPECT_EQ(s[1].name, "x");
  EXPECT_EQ(s[2].name, "x_2");
  EXPECT_TRUE(Contains(AllWarnings(*file), "node 2 'x' -> 'x_2'")) << AllWarnings(*file);
}

TEST(GltfSynthetic, UniformScaleFoldsIntoOffsetsAndNonUniformIsDropped) {
  for (const bool uniform : {true, false}) {
    GltfWriter w;
    const glm::dvec3 scale = uniform ? glm::dvec3(2.0) : glm::dvec3(1.0, 2.0, 1.0);
    glm::dmat4 root(1.0);
    root[0] *= scale.x;
    root[1] *= scale.y;
    root[2] *= scale.z;
    const glm::dmat4 child = root * Translation(0, 1, 0);
    const int ibm = w.Add(InverseBinds({root, child}), "MAT4");
    const std::string nodes = R"({"name":"root","children":[1],"scale":[)" + std::to_string(scale.x) + "," +
                              std::to_string(scale.y) + "," + std::to_string(scale.z) +
                              R"(]},{"name":"child","translation":[0,1,0]})";
    const Result<CharacterFile> file =
        Parse(w.Json(nodes, R"({"joints":[0,1],"inverseBindMatrices":)" + std::to_string(ibm) + "}"));
    ASSERT_TRUE(file.ok()) << file.message();
    // The child keeps its world position, two up: the scale is in its offset.
    EXPECT_NEAR(file->skeleton[1].offset.y, 2.0f, 1e-5f);
    const std::string warnings = AllWarnings(*file);
    EXPECT_TRUE(
        Contains(warnings, uniform ? "uniform scale folded into the offsets below it" : "non-uniform scale dropped"))
        << warnings;
    EXPECT_TRUE(Contains(warnings, "'root' (")) << warnings;
    EXPECT_FALSE(Contains(warnings, "'child' (")) << warnings;
  }
}

// One joint: STEP and LINEAR rotations, CUBICSPLINE translation, checked by hand.
TEST(GltfSynthetic, StepLinearAndCubicSplineSampling) {
  GltfWriter w;
  const glm::dquat quarter = AxisAngle(90, {0, 1, 0});
  const int two_keys = w.Add({0.0f, 0.5f}, "SCALAR");
  const int step = w.Add({0, 0, 0, 1, 0, static_cast<float>(quarter.y), 0, static_cast<float>(quarter.w)}, "VEC4");
  // 90 degrees about X, stored as its negative: the short way to it is still 90 degrees.
  const glm::dquat about_x = AxisAngle(90, {1, 0, 0});
  const int linear = w.Add({0, 0, 0, 1, -static_cast<float>(about_x.x), 0, 0, -static_cast<float>(about_x.w)}, "VEC4");
  // in-tangent, value, out-tangent per key: from 0 to 1 along X leaving with slope 2, arriving with 0.
  const int cubic = w.Add({0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0}, "VEC3");
  const int one_second = w.Add({0.0f, 1.0f}, "SCALAR");
  const std::string nodes = R"({"name":"root","children":[1]},{"name":"arm","translation":[0,1,0]})";
  const std::string animation =
      R"({"name":"test","channels":[{"sampler":0,"target":{"node":1,"path":"rotation"}},)"
      R"({"sampler":1,"target":{"node":0,"path":"rotation"}},{"sampler":2,"target":{"node":0,"path":"translation"}}],)"
      R"("samplers":[{"input":)" +
      std::to_string(two_keys) + R"(,"output":)" + std::to_string(step) +
      R"(,"interpolation":"STEP"},)"
      R"({"input":)" +
      std::to_string(two_keys) + R"(,"output":)" + std::to_string(linear) +
      R"(},)"
      R"({"input":)" +
      std::to_string(one_second) + R"(,"output":)" + std::to_string(cubic) + R"(,"interpolation":"CUBICSPLINE"}]})";
  const Result<CharacterFile> file = Parse(w.Json(nodes, R"({"joints":[0,1]})", animation));
  ASSERT_TRUE(file.ok()) << file.message();
  const Motion& m = *file->motion;
  ASSERT_EQ(m.frame_count(), 31u);  // keys 0.5 and 1 s apart: 30 Hz over 1 s
  // STEP holds the first key until the second's time.
  EXPECT_TRUE(test::RotationNear(ToGlmD(m.Frame(14)[1]), glm::dquat(1, 0, 0, 0), 1e-6));
  EXPECT_TRUE(test::RotationNear(ToGlmD(m.Frame(15)[1]), quarter, 1e-6));
  // LINEAR 7/15 of the way is 42 degrees about X: the short way, though the key is stored negated.
  EXPECT_TRUE(test::RotationNear(ToGlmD(m.Frame(7)[0]), AxisAngle(90.0 * 7.0 / 15.0, {1, 0, 0}), 1e-6));
  EXPECT_TRUE(test::RotationNear(ToGlmD(m.Frame(30)[0]), about_x, 1e-6));
  // Hermite at u = 1/2: p0/2 + m0/8 + p1/2 - m1/8 = 0 + 2/8 + 1/2 - 0 = 0.75.
  EXPECT_NEAR(m.root_positions[15].x, 0.75f, 1e-6f);
  EXPECT_NEAR(m.root_positions[30].x, 1.0f, 1e-6f);
  EXPECT_NEAR(m.root_positions[0].x, 0.0f, 1e-6f);
}

// Key times every 1/60 s give a 60 Hz clip starting at the first key.
TEST(GltfSynthetic, FrameRateComesFromTheKeys) {
  GltfWriter w;
  std::vector<float> times, values;
  for (int k = 0; k < 13; ++k) {
    times.push_back(0.5f + static_cast<float>(k) / 60.0f);
    values.insert(values.end(), {static_cast<float>(k), 0, 0});
  }
  const int t = w.Add(times, "SCALAR"), v = w.Add(values, "VEC3");
  const std::string animation =
      R"({"channels":[{"sampler":0,"target":{"node":0,"path":"translation"}}],"samplers":[{"input":)" +
      std::to_string(t) + R"(,"output":)" + std::to_string(v) + "}]}";
  const Result<CharacterFile> file = Parse(w.Json(R"({"name":"root"})", R"({"joints":[0]})", animation));
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_NEAR(file->motion->frame_time, 1.0 / 60.0, 1e-12);
  ASSERT_EQ(file->motion->frame_count(), 13u);
  for (size_t k = 0; k < 13; ++k) EXPECT_NEAR(file->motion->root_positions[k].x, static_cast<float>(k), 1e-4f);
}

// The bind pose differs from the node pose: a joint a channel drives takes the key as its local
// rotation, and one no channel drives shows its node rotation, not its rest (bind) rotation: each
// frame is what the file plays.
TEST(GltfSynthetic, FramesCarryNodeRotationsWhateverTheBindPose) {
  GltfWriter w;
  const glm::dquat tilt = AxisAngle(30, {0, 0, 1});
  // Bound upright (identity rotations), posed with b tilted 30 degrees.
  const int ibm = w.Add(InverseBinds({Translation(0, 1, 0), Translation(0, 2, 0), Translation(0, 3, 0)}), "MAT4");
  const glm::dquat key = AxisAngle(50, {1, 0, 0});
  const int t = w.Add({0.0f}, "SCALAR");
  const int v = w.Add({static_cast<float>(key.x), 0, 0, static_cast<float>(key.w)}, "VEC4");
  const std::string nodes =
      R"({"name":"a","children":[1],"translation":[0,1,0]},{"name":"b","children":[2],"translation":[0,1,0],)"
      R"("rotation":[0,0,)" +
      std::to_string(tilt.z) + "," + std::to_string(tilt.w) + R"(]},{"name":"c","translation":[0,1,0]})";
  const std::string animation =
      R"({"channels":[{"sampler":0,"target":{"node":2,"path":"rotation"}}],"samplers":[{"input":)" + std::to_string(t) +
      R"(,"output":)" + std::to_string(v) + "}]}";
  const Result<CharacterFile> file =
      Parse(w.Json(nodes, R"({"joints":[0,1,2],"inverseBindMatrices":)" + std::to_string(ibm) + "}", animation));
  ASSERT_TRUE(file.ok()) << file.message();
  const Skeleton& s = file->skeleton;
  EXPECT_TRUE(test::RotationNear(s[1].rest_rotation, kIdentityQuat, 1e-6));  // the bind pose
  EXPECT_TRUE(Contains(AllWarnings(*file), "'b' 30.0 deg (30.0 deg in the world)")) << AllWarnings(*file);
  const Motion& m = *file->motion;
  ASSERT_EQ(m.frame_count(), 1u);
  EXPECT_TRUE(test::RotationNear(ToGlmD(m.Frame(0)[1]), tilt, 1e-6));  // b: no channel, its node rotation
  EXPECT_TRUE(test::RotationNear(ToGlmD(m.Frame(0)[2]), key, 1e-6));   // c: its key
  EXPECT_TRUE(test::RotationNear(ToGlmD(m.Frame(0)[0]), glm::dquat(1, 0, 0, 0), 1e-6));
}

// A hip bob under a still root: the hips' animated translation is kept, carried by the root position
// (what the retarget's root motion follows), so the hips stand where the file puts them. A prop's
// bone that moves is not carried (it would move the body) and is named in a warning.
TEST(GltfSynthetic, AHipBobUnderAStillRootIsCarriedByTheRootPosition) {
  GltfWriter w;
  const int t = w.Add({0.0f, 1.0f}, "SCALAR");
  const int hips = w.Add({0, 1, 0, 0, 1.2f, 0.1f}, "VEC3");
  const int sword = w.Add({0.5f, 0, 0, 0.5f, 0.3f, 0}, "VEC3");
  const std::string nodes =
      R"({"name":"root","children":[1,4]},{"name":"hips","translation":[0,1,0],"children":[2]},)"
      R"({"name":"spine","translation":[0,0.5,0],"children":[3]},{"name":"head","translation":[0,0.5,0]},)"
      R"({"name":"sword","translation":[0.5,0,0]})";
  const std::string animation =
      R"({"channels":[{"sampler":0,"target":{"node":1,"path":"translation"}},{"sampler":1,"target":{"node":4,"path":"translation"}}],)"
      R"("samplers":[{"input":)" + std::to_string(t) + R"(,"output":)" + std::to_string(hips) + R"(},{"input":)" +
      std::to_string(t) + R"(,"output":)" + std::to_string(sword) + "}]}";
  const Result<CharacterFile> file = Parse(w.Json(nodes, R"({"joints":[0,1,2,3,4]})", animation));
  ASSERT_TRUE(file.ok()) << file.message();
  const Motion& m = *file->motion;
  ASSERT_GE(m.frame_count(), 2u);
  const size_t last = m.frame_count() - 1;
  EXPECT_NEAR(glm::length(m.root_positions[0]), 0.0f, 1e-6f);
  // The hips at the end: the root position plus their rest offset is where the file's key puts them.
  const Vec3 hips_at_end = m.root_positions[last] + file->skeleton[1].offset;
  EXPECT_NEAR(hips_at_end.x, 0.0f, 1e-5f);
  EXPECT_NEAR(hips_at_end.y, 1.2f, 1e-5f);
  EXPECT_NEAR(hips_at_end.z, 0.1f, 1e-5f);
  const std::string warnings = AllWarnings(*file);
  EXPECT_TRUE(Contains(warnings, "'sword'")) << warnings;
  EXPECT_FALSE(Contains(warnings, "'hips'")) << warnings;
}

TEST(GltfSynthetic, SkinsAreChosenByNameAndSeveralNeedAChoice) {
  GltfWriter w;
  const std::string nodes = R"({"name":"a","children":[1]},{"name":"b"},{"name":"hair"})";
  const std::string json = w.Json(nodes, R"({"name":"body","joints":[0,1]},{"name":"hair","joints":[2]})");
  const Result<CharacterFile> none = Parse(json);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.message(),
            "synthetic.gltf: has several skins and none was chosen; pick one by name (2 skins: body, hair)");
  LoadOptions options;
  options.skin = "hair";
  const Result<CharacterFile> hair = Parse(json, options);
  ASSERT_TRUE(hair.ok()) << hair.message();
  EXPECT_EQ(hair->skeleton.size(), 1u);
  options.skin = "tail";
  const Result<CharacterFile> tail = Parse(json, options);
  ASSERT_FALSE(tail.ok());
  EXPECT_EQ(tail.message(), "synthetic.gltf: has no skin named 'tail' (2 skins: body, hair)");
}

TEST(GltfSynthetic, ClipsNamedOrNumberedAndSkeletonOnlyReadsNone) {
  GltfWriter w;
  const int t = w.Add({0.0f}, "SCALAR");
  const int v = w.Add({0, 0, 0, 1}, "VEC4");
  const std::string one = R"({"channels":[{"sampler":0,"target":{"node":0,"path":"rotation"}}],"samplers":[{"input":)" +
                          std::to_string(t) + R"(,"output":)" + std::to_string(v) + "}]";
  const std::string json = w.Json(R"({"name":"root"})", R"({"joints":[0]})", one + R"(,"name":"wave"},)" + one + "}");
  const Result<CharacterFile> skeleton = Parse(json, SkeletonOnly());
  ASSERT_TRUE(skeleton.ok()) << skeleton.message();
  EXPECT_EQ(skeleton->clips, (std::vector<std::string>{"wave", "animation 1"}));
  EXPECT_FALSE(skeleton->motion.has_value());
  LoadOptions options;
  options.clip = "animation 1";
  const Result<CharacterFile> second = Parse(json, options);
  ASSERT_TRUE(second.ok()) << second.message();
  EXPECT_TRUE(second->motion.has_value());
  // No animation at all: no clip, no motion.
  const Result<CharacterFile> still = Parse(GltfWriter().Json(R"({"name":"root"})", R"({"joints":[0]})"));
  ASSERT_TRUE(still.ok()) << still.message();
  EXPECT_TRUE(still->clips.empty());
  EXPECT_FALSE(still->motion.has_value());
}

}  // namespace
}  // namespace animera
