// SPDX-License-Identifier: MIT
//
// glTF output (io/gltf_writer.h) of a skeleton alone and of a retarget onto it, read back by importers we did
// not write (assimp, and TinyGLTF's loader; gltf_writer_harness.h): keys, both containers, axis conversion,
// names that are not UTF-8, and what the writer refuses.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <glm/gtc/type_ptr.hpp>

#include "base/text_reader.h"
#include "gltf_writer_harness.h"

namespace animera {
namespace {

using namespace gltf_writer_harness;

const aiNode* FindNode(const aiNode* node, const std::string& name) {
  if (name == node->mName.C_Str()) return node;
  for (unsigned i = 0; i < node->mNumChildren; ++i) {
    if (const aiNode* found = FindNode(node->mChildren[i], name)) return found;
  }
  return nullptr;
}

TEST(GltfWriter, RetargetOntoHumanIkReadsBackInAssimpKeyForKey) {
  const Retargeted c = RetargetCmuOnto(Builtin("humanik"));
  const std::string path = TempPath("humanik.glb");
  GltfWriteOptions options;
  options.animation_name = "01_01";
  Result<GltfReport> report = SaveGltf(path, c.target, &c.motion, options);
  ASSERT_TRUE(report.ok()) << report.message();
  EXPECT_TRUE(report->warnings.empty()) << report->warnings.front();
  EXPECT_EQ(report->animated_nodes, c.target.size());

  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path, 0);
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  // The node hierarchy is the skeleton's, with its rest offsets in metres.
  for (size_t j = 0; j < c.target.size(); ++j) {
    const Joint& joint = c.target[j];
    const aiNode* node = FindNode(scene->mRootNode, joint.name);
    ASSERT_NE(node, nullptr) << joint.name;
    if (joint.parent == kNoParent) {
      EXPECT_EQ(node, scene->mRootNode) << joint.name;  // the scene's one top node
    } else {
      ASSERT_NE(node->mParent, nullptr) << joint.name;
      EXPECT_EQ(std::string(node->mParent->mName.C_Str()), c.target[joint.parent].name) << joint.name;
    }
    EXPECT_EQ(node->mNumChildren, static_cast<unsigned>(std::count_if(c.target.joints().begin(), c.target.joints().end(),
                                                                       [&](const Joint& k) { return k.parent == static_cast<int>(j); })));
    aiVector3D scaling, position;
    aiQuaternion rotation;
    node->mTransformation.Decompose(scaling, rotation, position);
    EXPECT_NEAR(position.x, joint.offset.x / 100, 1e-6) << joint.name;
    EXPECT_NEAR(position.y, joint.offset.y / 100, 1e-6) << joint.name;
    EXPECT_NEAR(position.z, joint.offset.z / 100, 1e-6) << joint.name;
    EXPECT_TRUE(test::RotationNear(ToGlmD(rotation), ToGlmD(joint.rest_rotation), 1e-6)) << joint.name;
  }

  ASSERT_EQ(scene->mNumAnimations, 1u);
  const aiAnimation& animation = *scene->mAnimations[0];
  EXPECT_EQ(std::string(animation.mName.C_Str()), "01_01");
  ASSERT_GT(animation.mTicksPerSecond, 0);
  const size_t frames = c.motion.frame_count();
  ASSERT_GT(frames, 2000u);
  size_t rotation_channels = 0, keys = 0;
  for (unsigned k = 0; k < animation.mNumChannels; ++k) {
    const aiNodeAnim& channel = *animation.mChannels[k];
    const int j = c.target.Find(channel.mNodeName.C_Str());
    ASSERT_GE(j, 0) << channel.mNodeName.C_Str();
    ASSERT_EQ(channel.mNumRotationKeys, frames) << c.target[j].name;
    ++rotation_channels;
    for (size_t f = 0; f < frames; ++f) {
      const aiQuatKey& key = channel.mRotationKeys[f];
      // Key times are floats, f * frame_time rounded (checked bit for bit through TinyGLTF below), and
      // assimp turns them into float milliseconds, rounding again: within two float steps.
      const double t = static_cast<double>(f) * c.motion.frame_time;
      ASSERT_NEAR(key.mTime / animation.mTicksPerSecond, t, 2.5e-7 * std::max(1.0, t)) << f;
      ASSERT_TRUE(test::RotationNear(ToGlmD(key.mValue), ToGlmD(c.motion.Frame(f)[j]), 1e-5)) << c.target[j].name << " frame " << f;
      ++keys;
    }
    if (static_cast<size_t>(j) == c.motion.translated_joint) {
      ASSERT_EQ(channel.mNumPositionKeys, frames);
      for (size_t f = 0; f < frames; f += 7) {
        const aiVector3D& p = channel.mPositionKeys[f].mValue;
        const Vec3& want = c.motion.root_positions[f];
        ASSERT_NEAR(p.x, want.x / 100, 1e-6) << f;
        ASSERT_NEAR(p.y, want.y / 100, 1e-6) << f;
        ASSERT_NEAR(p.z, want.z / 100, 1e-6) << f;
      }
    }
  }
  EXPECT_EQ(rotation_channels, c.target.size());
  EXPECT_EQ(keys, frames * c.target.size());
  std::remove(path.c_str());
}

TEST(GltfWriter, TinyGltfReadsBothContainersWithoutWarnings) {
  const Retargeted c = RetargetCmuOnto(Builtin("humanik"));
  for (const char* name : {"humanik.glb", "humanik.gltf"}) {
    SCOPED_TRACE(name);
    const std::string path = TempPath(name);
    Result<GltfReport> report = SaveGltf(path, c.target, &c.motion, GltfWriteOptions{});
    ASSERT_TRUE(report.ok()) << report.message();
    std::string warnings;
    const tinygltf::Model m = LoadTiny(path, &warnings);
    EXPECT_EQ(warnings, "");
    EXPECT_EQ(m.asset.version, "2.0");
    ASSERT_EQ(m.buffers.size(), 1u);
    if (std::string(name).ends_with(".gltf")) {
      Result<std::string> text = ReadFile(path);
      ASSERT_TRUE(text.ok());
      EXPECT_NE(text->find("\"uri\": \"data:application/octet-stream;base64,"), std::string::npos);
    }
    for (size_t a = 0; a < m.accessors.size(); ++a) {
      const tinygltf::Accessor& accessor = m.accessors[a];
      const tinygltf::BufferView& view = m.bufferViews[accessor.bufferView];
      const size_t size = 4 * static_cast<size_t>(tinygltf::GetNumComponentsInType(static_cast<uint32_t>(accessor.type)));
      EXPECT_EQ((view.byteOffset + accessor.byteOffset) % 4, 0u) << "accessor " << a;
      EXPECT_LE(accessor.byteOffset + accessor.count * size, view.byteLength) << "accessor " << a;
      EXPECT_LE(view.byteOffset + view.byteLength, m.buffers[0].data.size()) << "accessor " << a;
    }
    ASSERT_EQ(m.animations.size(), 1u);
    const int times = m.animations[0].samplers[0].input;
    ASSERT_EQ(m.accessors[times].minValues.size(), 1u);
    EXPECT_EQ(m.accessors[times].minValues[0], 0.0);
    EXPECT_EQ(m.accessors[times].maxValues[0], Element(m, times, c.motion.frame_count() - 1)[0]);
    for (size_t f = 0; f < c.motion.frame_count(); ++f) {
      ASSERT_EQ(Element(m, times, f)[0], static_cast<float>(static_cast<double>(f) * c.motion.frame_time)) << f;
    }
    for (const tinygltf::AnimationSampler& s : m.animations[0].samplers) {
      EXPECT_EQ(s.interpolation, "LINEAR");
      EXPECT_EQ(s.input, times);
    }
    // The skin's inverse bind matrices undo the nodes' rest pose.
    ASSERT_EQ(m.skins.size(), 1u);
    const std::vector<glm::dmat4> world = PosedWorlds(m, -1, 0);
    for (size_t j = 0; j < m.skins[0].joints.size(); ++j) {
      const std::vector<double> ibm = Element(m, m.skins[0].inverseBindMatrices, j);
      const glm::dmat4 product = world[m.skins[0].joints[j]] * glm::make_mat4(ibm.data());
      for (int col = 0; col < 4; ++col) {
        for (int row = 0; row < 4; ++row) EXPECT_NEAR(product[col][row], col == row ? 1.0 : 0.0, 1e-5) << "joint " << j;
      }
    }
    std::remove(path.c_str());
  }
}

TEST(GltfWriter, SkeletonAxesAreConvertedToGltfs) {
  // A Z-up Blender rig and a left-handed Unity one: every joint's posed world position and rotation
  // in the file is the skeleton's seen through the conversion matrix, a mirror included.
  for (const char* spec : {"blender", "unity", "up=x,forward=-z,hand=left,unit=mm"}) {
    SCOPED_TRACE(spec);
    const AxisConvention axes = ParseAxisConvention(spec).value();
    SkeletonBuilder builder("axes");
    builder.SetAxes(axes);
    builder.Add("root", "", Vec3(10, 20, 30), FromGlm(glm::angleAxis(0.3, glm::normalize(glm::dvec3(1, 2, 3)))));
    builder.Add("a", "root", Vec3(40, 0, 5), FromGlm(glm::angleAxis(-0.7, glm::dvec3(0, 0, 1))));
    builder.Add("b", "a", Vec3(0, 30, -10));
    builder.Add("c", "root", Vec3(-5, -25, 15), FromGlm(glm::angleAxis(1.1, glm::dvec3(0, 1, 0))));
    const Skeleton skeleton = builder.Build().value();
    Motion motion;
    motion.joint_count = skeleton.size();
    motion.frame_time = 0.05;
    for (size_t f = 0; f < 3; ++f) {
      for (size_t j = 0; j < skeleton.size(); ++j) {
        const double angle = 0.2 + 0.4 * static_cast<double>(f) + 0.3 * static_cast<double>(j);
        motion.rotations.push_back(FromGlm(glm::angleAxis(angle, glm::normalize(glm::dvec3(1.0 + static_cast<double>(j), -2, 0.5)))));
      }
      motion.root_positions.push_back(Vec3(3.0f * static_cast<float>(f), 50, -7));
    }
    const std::string path = TempPath("axes.glb");
    ASSERT_TRUE(SaveGltf(path, skeleton, &motion, GltfWriteOptions{}).ok());
    const tinygltf::Model m = LoadTiny(path);
    const glm::dmat3 convert = ConversionMatrix(axes, kGltfAxes);
    const glm::dmat3 q = convert / std::cbrt(std::abs(glm::determinant(convert)));
    for (size_t f = 0; f < motion.frame_count(); ++f) {
      const std::vector<glm::dmat4> world = PosedWorlds(m, 0, f);
      const Posed want = Pose(skeleton, motion, f);
      for (size_t j = 0; j < skeleton.size(); ++j) {
        const glm::dvec3 position = convert * want.position[j];
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(world[j][3][k], position[k], 1e-6) << skeleton[j].name << " frame " << f;
        const glm::dmat3 rotation = q * glm::mat3_cast(want.rotation[j]) * glm::transpose(q);
        for (int col = 0; col < 3; ++col) {
          for (int row = 0; row < 3; ++row) EXPECT_NEAR(world[j][col][row], rotation[col][row], 1e-6) << skeleton[j].name;
        }
      }
    }
    std::remove(path.c_str());
  }
}

TEST(GltfWriter, ASkeletonAloneHasNoAnimation) {
  const Skeleton humanik = Builtin("humanik");
  Result<GltfBytes> bytes = FormatGltf(humanik, nullptr, GltfWriteOptions{});
  ASSERT_TRUE(bytes.ok()) << bytes.message();
  EXPECT_EQ(bytes->report.animated_nodes, 0u);
  EXPECT_EQ(bytes->bytes.substr(0, 4), "glTF");
  Motion empty;
  empty.joint_count = humanik.size();
  Result<GltfBytes> no_frames = FormatGltf(humanik, &empty, GltfWriteOptions{});
  ASSERT_TRUE(no_frames.ok()) << no_frames.message();
  ASSERT_EQ(no_frames->report.warnings.size(), 1u);
  EXPECT_NE(no_frames->report.warnings[0].find("no frames"), std::string::npos);
}

TEST(GltfWriter, RejectsWhatItCannotWrite) {
  const Skeleton humanik = Builtin("humanik");
  Motion wrong;
  wrong.joint_count = 3;
  wrong.rotations.resize(3);
  wrong.root_positions.resize(1);
  Result<GltfBytes> bad = FormatGltf(humanik, &wrong, GltfWriteOptions{});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("3 joints"), std::string::npos) << bad.message();
  Result<GltfReport> extension = SaveGltf(TempPath("x.txt"), humanik, nullptr, GltfWriteOptions{});
  ASSERT_FALSE(extension.ok());
  EXPECT_NE(extension.message().find(".glb, .gltf or .vrm"), std::string::npos) << extension.message();
  GltfWriteOptions missing;
  missing.base_file = TempPath("no_such_file.glb");
  EXPECT_FALSE(FormatGltf(humanik, nullptr, missing).ok());
}

TEST(GltfWriter, NamesThatAreNotUtf8AreWrittenAsUtf8) {
  // A BVH joint name may be any bytes, here Latin-1's "H\xfcfte": JSON is UTF-8, so the byte that is no
  // UTF-8 becomes U+FFFD and the file still reads back.
  SkeletonBuilder builder("latin1");
  builder.Add("H\xfc" "fte", "", Vec3(0, 1, 0));
  builder.Add("Spine", "H\xfc" "fte", Vec3(0, 0.2f, 0));
  Result<Skeleton> skeleton = builder.Build("latin1.bvh");
  ASSERT_TRUE(skeleton.ok()) << skeleton.message();
  for (const char* name : {"latin1.gltf", "latin1.glb"}) {
    SCOPED_TRACE(name);
    const std::string path = TempPath(name);
    Result<GltfReport> report = SaveGltf(path, *skeleton, nullptr, GltfWriteOptions{});
    ASSERT_TRUE(report.ok()) << report.message();
    const tinygltf::Model m = LoadTiny(path);
    ASSERT_EQ(m.nodes.size(), 2u);
    EXPECT_EQ(m.nodes[0].name, "H\xef\xbf\xbd" "fte");
    EXPECT_EQ(m.nodes[1].name, "Spine");
    std::remove(path.c_str());
  }
}

}  // namespace
}  // namespace animera
