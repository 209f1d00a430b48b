// SPDX-License-Identifier: MIT
//
// glTF output written into files made elsewhere: assimp's simple_skin with unnamed nodes, castle's avatar
// whose nodes are not in the bind pose, a moved joint below a scaled one, and joints the file has no node for.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "gltf_writer_harness.h"

namespace animera {
namespace {

using namespace gltf_writer_harness;

std::string SimpleSkin() {
  return (std::filesystem::path(ANIMERA_CAPTURE_DIR).parent_path() / "glTF2/simple_skin/simple_skin.gltf").string();
}
constexpr const char* kAvatar = "/usr/share/doc/castle-game-engine-doc/examples/fps_game/data/avatar/avatar.gltf";

TEST(GltfWriter, SimpleSkinKeepsItsMeshAndSkinWithUnnamedNodes) {
  Result<CharacterFile> character = LoadCharacter(SimpleSkin(), SkeletonOnly());
  ASSERT_TRUE(character.ok()) << character.message();
  const Skeleton& skeleton = character->skeleton;
  ASSERT_EQ(skeleton.size(), 2u);
  EXPECT_EQ(skeleton[0].name, "node 1");
  const Motion motion = Swing(skeleton, 40);
  const std::string path = TempPath("simple_skin.gltf");
  GltfWriteOptions options;
  options.base_file = SimpleSkin();
  options.animation_name = "swing";
  Result<GltfReport> report = SaveGltf(path, skeleton, &motion, options);
  ASSERT_TRUE(report.ok()) << report.message();
  EXPECT_TRUE(report->warnings.empty()) << report->warnings.front();
  EXPECT_EQ(report->animated_nodes, 2u);
  const SceneCounts before = Count(SimpleSkin()), after = Count(path);
  EXPECT_EQ(after.vertices, before.vertices);
  EXPECT_EQ(after.vertices, std::vector<unsigned>{10});
  EXPECT_EQ(after.bones, before.bones);
  EXPECT_EQ(after.bones, std::vector<unsigned>{2});
  EXPECT_EQ(after.animations, 2u);
  const tinygltf::Model m = LoadTiny(path);
  ExpectNodesFollowTheSkeleton(m, FindAnimation(m, "swing"), skeleton, motion, 1);
  std::remove(path.c_str());
}

TEST(GltfWriter, AvatarWhoseNodesAreNotInTheBindPoseKeepsEverything) {
  ASSERT_TRUE(std::filesystem::exists(kAvatar)) << kAvatar << " is missing: install castle-game-engine-doc (tools/setup.sh does)";
  Result<CharacterFile> character = LoadCharacter(kAvatar, SkeletonOnly());
  ASSERT_TRUE(character.ok()) << character.message();
  const Skeleton& skeleton = character->skeleton;
  const Motion motion = Swing(skeleton, 60);
  const std::string path = TempPath("avatar.glb");
  GltfWriteOptions options;
  options.base_file = kAvatar;
  options.animation_name = "walk";  // the avatar has a "walk": the new one becomes "walk 2"
  Result<GltfReport> report = SaveGltf(path, skeleton, &motion, options);
  ASSERT_TRUE(report.ok()) << report.message();
  EXPECT_TRUE(report->warnings.empty()) << report->warnings.front();
  EXPECT_EQ(report->animated_nodes, skeleton.size());
  const SceneCounts before = Count(kAvatar), after = Count(path);
  EXPECT_EQ(after.vertices, before.vertices);
  EXPECT_EQ(after.vertices.size(), 3u);
  EXPECT_EQ(after.bones, before.bones);
  EXPECT_EQ(after.materials, before.materials);
  EXPECT_EQ(after.animations, 6u);
  const tinygltf::Model m = LoadTiny(path);
  ASSERT_GE(FindAnimation(m, "walk 2"), 0);
  ExpectNodesFollowTheSkeleton(m, FindAnimation(m, "walk 2"), skeleton, motion, 1);
  LoadOptions clip;
  clip.clip = "walk 2";
  Result<CharacterFile> back = LoadCharacter(path, clip);
  ASSERT_TRUE(back.ok()) << back.message();
  ASSERT_EQ(back->motion->frame_count(), motion.frame_count());
  for (size_t f = 0; f < motion.frame_count(); ++f) {
    for (size_t j = 0; j < skeleton.size(); ++j) {
      ASSERT_TRUE(test::RotationNear(back->motion->Frame(f)[j], motion.Frame(f)[j], 1e-5)) << skeleton[j].name << " frame " << f;
    }
  }
  std::remove(path.c_str());
}

TEST(GltfWriter, AMovedJointBelowAScaledJointLandsWhereTheSkeletonSays) {
  // A "Root" joint scaled by 2 (no inverse bind matrices: the rest pose is the nodes' pose) above
  // "Hips", the joint the motion moves: the skeleton is rigid (the reader folds the scale into Hips'
  // offset), so the node's translation is the motion's position with the scale undone.
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.nodes.resize(2);
  m.nodes[0].name = "Root";
  m.nodes[0].scale = {2.0, 2.0, 2.0};
  m.nodes[0].rotation = {0.0, std::sin(0.3), 0.0, std::cos(0.3)};
  m.nodes[0].children = {1};
  m.nodes[1].name = "Hips";
  m.nodes[1].translation = {0.0, 0.5, 0.0};
  tinygltf::Skin skin;
  skin.joints = {0, 1};
  m.skins.push_back(skin);
  tinygltf::Scene scene;
  scene.nodes = {0};
  m.scenes.push_back(scene);
  const std::string base = TempPath("scaled_root.gltf");
  {
    tinygltf::TinyGLTF writer;
    std::ofstream out(base);
    ASSERT_TRUE(writer.WriteGltfSceneToStream(&m, out, true, false));
  }
  Result<CharacterFile> character = LoadCharacter(base, SkeletonOnly());
  ASSERT_TRUE(character.ok()) << character.message();
  const Skeleton& skeleton = character->skeleton;
  ASSERT_EQ(skeleton.size(), 2u);
  EXPECT_NEAR(skeleton[1].offset.y, 1.0f, 1e-6f);
  Motion motion = Swing(skeleton, 10);
  motion.translated_joint = 1;
  for (size_t f = 0; f < motion.frame_count(); ++f) motion.root_positions[f] = Vec3(0.1f * static_cast<float>(f), 1.0f, 0.3f);
  GltfWriteOptions options;
  options.base_file = base;
  Result<GltfBytes> bytes = FormatGltf(skeleton, &motion, options);
  ASSERT_TRUE(bytes.ok()) << bytes.message();
  EXPECT_TRUE(bytes->report.warnings.empty()) << bytes->report.warnings.front();
  tinygltf::TinyGLTF loader;
  tinygltf::Model written;
  std::string error, warning;
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&written, &error, &warning, reinterpret_cast<const unsigned char*>(bytes->bytes.data()),
                                          static_cast<unsigned>(bytes->bytes.size())))
      << error;
  ExpectNodesFollowTheSkeleton(written, 0, skeleton, motion, 1);
  std::remove(base.c_str());
}

TEST(GltfWriter, JointsWithoutANodeAreReportedAndTheRestWritten) {
  Result<CharacterFile> character = LoadCharacter(SimpleSkin(), SkeletonOnly());
  ASSERT_TRUE(character.ok()) << character.message();
  SkeletonBuilder builder;
  builder.Add("node 1", "", character->skeleton[0].offset);
  builder.Add("node 2", "node 1", character->skeleton[1].offset);
  builder.Add("Tail", "node 2", Vec3(0, 1, 0));
  const Skeleton skeleton = builder.Build().value();
  const Motion motion = Swing(skeleton, 5);
  GltfWriteOptions options;
  options.base_file = SimpleSkin();
  Result<GltfBytes> bytes = FormatGltf(skeleton, &motion, options);
  ASSERT_TRUE(bytes.ok()) << bytes.message();
  EXPECT_EQ(bytes->report.animated_nodes, 2u);
  ASSERT_EQ(bytes->report.warnings.size(), 1u);
  EXPECT_NE(bytes->report.warnings[0].find("joint 'Tail'"), std::string::npos) << bytes->report.warnings[0];

  // A skeleton whose rest pose is neither the file's node pose nor its bind pose is named.
  SkeletonBuilder turned;
  turned.Add("node 1", "", character->skeleton[0].offset, character->skeleton[0].rest_rotation);
  turned.Add("node 2", "node 1", character->skeleton[1].offset, FromGlm(glm::angleAxis(0.5, glm::dvec3(0, 0, 1))));
  Result<GltfBytes> warned = FormatGltf(turned.Build().value(), nullptr, options);
  ASSERT_TRUE(warned.ok()) << warned.message();
  ASSERT_EQ(warned->report.warnings.size(), 1u);
  EXPECT_NE(warned->report.warnings[0].find("joint 'node 2': its rest rotation is 28.6 degrees from both"), std::string::npos)
      << warned->report.warnings[0];

  options.skin = "Body";
  Result<GltfBytes> no_skin = FormatGltf(skeleton, &motion, options);
  ASSERT_FALSE(no_skin.ok());
  EXPECT_NE(no_skin.message().find("no skin named 'Body' (its skins: 'skin 0')"), std::string::npos) << no_skin.message();
}

}  // namespace
}  // namespace animera
