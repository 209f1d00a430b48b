// SPDX-License-Identifier: MIT
//
// glTF output (io/gltf_writer.h), read back by importers we did not write (assimp, and TinyGLTF's own
// loader) and by our glTF reader: a retarget as a skeleton-only file, axis conversion, and a retarget
// written into a skinned character's own file, which must keep its meshes, materials, skin, images and
// extensions and play the retarget on its nodes.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include "base/text_reader.h"
#include "io/formats.h"
#include "io/gltf_writer.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "rig/retarget_clip.h"
#include "allocation_counter.h"
#include "test_support.h"

namespace animera {
namespace {

std::string TempPath(const std::string& name) { return ::testing::TempDir() + "/animera_gltf_writer_" + name; }

std::string SimpleSkin() {
  return (std::filesystem::path(ANIMERA_CAPTURE_DIR).parent_path() / "glTF2/simple_skin/simple_skin.gltf").string();
}
constexpr const char* kAvatar = "/usr/share/doc/castle-game-engine-doc/examples/fps_game/data/avatar/avatar.gltf";

struct Retargeted {
  Skeleton target;
  Motion motion;
};
// CMU 01_01 through the automatic map onto `target`, as `animera retarget` does.
Retargeted RetargetCmuOnto(const Skeleton& target) {
  Result<CharacterFile> source = LoadCharacter(test::Capture("01_01.bvh"));
  EXPECT_TRUE(source.ok()) << source.message();
  Result<Retarget> rig = BuildRetarget(source->skeleton, target, AutoJointMap(source->skeleton, target));
  EXPECT_TRUE(rig.ok()) << rig.message();
  return {target, RetargetClip(*rig, *source->motion)};
}

Skeleton Builtin(const std::string& name) {
  Result<CharacterFile> file = LoadCharacter(name, SkeletonOnly());
  EXPECT_TRUE(file.ok()) << file.message();
  return file->skeleton;
}

// ---------------------------------------------------------------------------------------------------
// Reading written files without our reader: assimp, and TinyGLTF's model evaluated by hand.

const aiNode* FindNode(const aiNode* node, const std::string& name) {
  if (name == node->mName.C_Str()) return node;
  for (unsigned i = 0; i < node->mNumChildren; ++i) {
    if (const aiNode* found = FindNode(node->mChildren[i], name)) return found;
  }
  return nullptr;
}

glm::dquat ToGlmD(const aiQuaternion& q) { return glm::dquat(q.w, q.x, q.y, q.z); }

tinygltf::Model LoadTiny(const std::string& path, std::string* warnings = nullptr) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string error, warning;
  const bool ok = path.ends_with(".gltf") ? loader.LoadASCIIFromFile(&model, &error, &warning, path)
                                          : loader.LoadBinaryFromFile(&model, &error, &warning, path);
  EXPECT_TRUE(ok) << path << ": " << error;
  if (warnings != nullptr) *warnings = warning;
  return model;
}

// Element `i` of a float accessor, its components in order.
std::vector<double> Element(const tinygltf::Model& m, int accessor, size_t i) {
  const tinygltf::Accessor& a = m.accessors[accessor];
  const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
  const size_t width = static_cast<size_t>(tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type)));
  const size_t stride = v.byteStride != 0 ? v.byteStride : 4 * width;
  EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  EXPECT_LT(i, a.count);
  std::vector<double> out(width);
  for (size_t c = 0; c < width; ++c) {
    float value = 0;
    std::memcpy(&value, m.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset + i * stride + 4 * c, 4);
    out[c] = value;
  }
  return out;
}

glm::dmat4 NodeMatrix(const std::vector<double>& t, const std::vector<double>& r, const std::vector<double>& s) {
  glm::dmat4 m(1.0);
  if (t.size() == 3) m = glm::translate(m, glm::dvec3(t[0], t[1], t[2]));
  if (r.size() == 4) m = m * glm::mat4_cast(glm::dquat(r[3], r[0], r[1], r[2]));
  if (s.size() == 3) m = glm::scale(m, glm::dvec3(s[0], s[1], s[2]));
  return m;
}

// Every node's world transform when animation `animation` (-1: none) is at its key `key`: the node's
// own translation, rotation and scale, with the animation's channels' values put in (a channel with
// fewer keys holds its last).
std::vector<glm::dmat4> PosedWorlds(const tinygltf::Model& m, int animation, size_t key) {
  std::vector<std::vector<double>> t(m.nodes.size()), r(m.nodes.size()), s(m.nodes.size());
  for (size_t n = 0; n < m.nodes.size(); ++n) {
    EXPECT_TRUE(m.nodes[n].matrix.empty()) << "node " << n;
    t[n] = m.nodes[n].translation, r[n] = m.nodes[n].rotation, s[n] = m.nodes[n].scale;
  }
  if (animation >= 0) {
    const tinygltf::Animation& a = m.animations[animation];
    for (const tinygltf::AnimationChannel& c : a.channels) {
      const int output = a.samplers[c.sampler].output;
      const std::vector<double> value = Element(m, output, std::min(key, m.accessors[output].count - 1));
      (c.target_path == "rotation" ? r : c.target_path == "translation" ? t : s)[c.target_node] = value;
    }
  }
  std::vector<int> parent(m.nodes.size(), -1);
  for (size_t n = 0; n < m.nodes.size(); ++n) {
    for (int child : m.nodes[n].children) parent[child] = static_cast<int>(n);
  }
  std::vector<glm::dmat4> world(m.nodes.size());
  std::vector<char> done(m.nodes.size(), 0);
  for (size_t n = 0; n < m.nodes.size(); ++n) {
    std::vector<int> chain;
    for (int k = static_cast<int>(n); k != -1 && !done[k]; k = parent[k]) chain.push_back(k);
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      const glm::dmat4 local = NodeMatrix(t[*it], r[*it], s[*it]);
      world[*it] = parent[*it] == -1 ? local : world[parent[*it]] * local;
      done[*it] = 1;
    }
  }
  return world;
}

glm::dquat RotationOf(const glm::dmat4& m) {
  glm::dmat3 r(m);
  for (int c = 0; c < 3; ++c) r[c] = glm::normalize(r[c]);
  return glm::quat_cast(r);
}

int FindAnimation(const tinygltf::Model& m, const std::string& name) {
  for (size_t a = 0; a < m.animations.size(); ++a) {
    if (m.animations[a].name == name) return static_cast<int>(a);
  }
  return -1;
}

// The node of a name as the glTF reader gives it: the node's name, "node N" for an unnamed node N.
int FindNodeIndex(const tinygltf::Model& m, const std::string& name) {
  for (size_t n = 0; n < m.nodes.size(); ++n) {
    if ((m.nodes[n].name.empty() ? "node " + std::to_string(n) : m.nodes[n].name) == name) return static_cast<int>(n);
  }
  return -1;
}

// A skeleton's world transforms in a frame of a motion on it, in its own coordinates (double).
struct Posed {
  std::vector<glm::dquat> rotation;
  std::vector<glm::dvec3> position;
};
Posed Pose(const Skeleton& skeleton, const Motion& motion, size_t frame) {
  Posed p;
  for (size_t j = 0; j < skeleton.size(); ++j) {
    const Joint& joint = skeleton[j];
    const glm::dquat local = ToGlmD(motion.Frame(frame)[j]);
    const glm::dvec3 offset(j == motion.translated_joint ? motion.root_positions[frame] : joint.offset);
    if (joint.parent == kNoParent) {
      p.rotation.push_back(local);
      p.position.push_back(offset);
    } else {
      p.rotation.push_back(p.rotation[joint.parent] * local);
      p.position.push_back(p.position[joint.parent] + p.rotation[joint.parent] * offset);
    }
  }
  return p;
}

// A motion as a glTF player plays its written keys: at their float times, slerp and lerp between.
class Played {
 public:
  explicit Played(const Motion& motion) : motion_(motion) {
    for (size_t f = 0; f < motion.frame_count(); ++f) times_.push_back(static_cast<float>(static_cast<double>(f) * motion.frame_time));
  }
  glm::dquat Rotation(size_t joint, double t) const {
    const auto [k, u] = Locate(t);
    return glm::slerp(ToGlmD(motion_.Frame(k)[joint]), ToGlmD(motion_.Frame(k + 1)[joint]), u);
  }
  glm::dvec3 RootPosition(double t) const {
    const auto [k, u] = Locate(t);
    return glm::mix(glm::dvec3(motion_.root_positions[k]), glm::dvec3(motion_.root_positions[k + 1]), u);
  }

 private:
  std::pair<size_t, double> Locate(double t) const {
    if (t <= times_.front()) return {0, 0.0};
    if (t >= times_.back()) return {times_.size() - 2, 1.0};
    const size_t k = static_cast<size_t>(std::upper_bound(times_.begin(), times_.end(), t) - times_.begin()) - 1;
    return {k, (t - times_[k]) / (times_[k + 1] - times_[k])};
  }
  const Motion& motion_;
  std::vector<double> times_;
};

// ---------------------------------------------------------------------------------------------------
// Skeleton-only files.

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

// ---------------------------------------------------------------------------------------------------
// Into a character's own file.

// 1x1 PNG: an image for the material, carried byte for byte.
const std::vector<unsigned char> kPixelPng = {
    0x89, 0x50, 0x4E, 0x47, 0x0D, 0x0A, 0x1A, 0x0A, 0x00, 0x00, 0x00, 0x0D, 0x49, 0x48, 0x44, 0x52, 0x00, 0x00, 0x00, 0x01,
    0x00, 0x00, 0x00, 0x01, 0x08, 0x02, 0x00, 0x00, 0x00, 0x90, 0x77, 0x53, 0xDE, 0x00, 0x00, 0x00, 0x0C, 0x49, 0x44, 0x41,
    0x54, 0x08, 0xD7, 0x63, 0xF8, 0xCF, 0xC0, 0x00, 0x00, 0x03, 0x01, 0x01, 0x00, 0x18, 0xDD, 0x8D, 0xB0, 0x00, 0x00, 0x00,
    0x00, 0x49, 0x45, 0x4E, 0x44, 0xAE, 0x42, 0x60, 0x82};

int AddView(tinygltf::Model& m, const void* bytes, size_t size, int target = 0) {
  std::vector<unsigned char>& data = m.buffers[0].data;
  while (data.size() % 4 != 0) data.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = size;
  view.target = target;
  data.insert(data.end(), static_cast<const unsigned char*>(bytes), static_cast<const unsigned char*>(bytes) + size);
  m.bufferViews.push_back(view);
  return static_cast<int>(m.bufferViews.size() - 1);
}

int AddAccessorOf(tinygltf::Model& m, int view, int component, int type, size_t count) {
  tinygltf::Accessor a;
  a.bufferView = view;
  a.componentType = component;
  a.type = type;
  a.count = count;
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size() - 1);
}

void SetTrs(tinygltf::Node& node, const glm::dmat4& m) {
  const double scale = glm::length(glm::dvec3(m[0]));
  const glm::dquat r = glm::normalize(glm::quat_cast(glm::dmat3(m) / scale));
  node.translation = {m[3][0], m[3][1], m[3][2]};
  node.rotation = {r.x, r.y, r.z, r.w};
  if (std::abs(scale - 1.0) > 1e-9) node.scale = {scale, scale, scale};
}

glm::dmat4 Rigid(const glm::dquat& r, const glm::dvec3& t) {
  glm::dmat4 m = glm::mat4_cast(r);
  m[3] = glm::dvec4(t, 1.0);
  return m;
}

// HumanIK as a skinned glTF, with what exporters leave in such files: a top node "Armature" above the
// hips, turned 90 degrees about X and scaled by 0.5; a node between Spine1 and Spine2 that is no joint;
// arms whose nodes' pose is 40 degrees from the bind pose (as in castle's avatar); a mesh of one
// triangle per joint skinned to it; a textured material with an extension; node extras; and an
// animation of its own. Its bind pose is HumanIK's rest pose, in metres; in the nodes' pose the left
// forearm is also 3 cm longer.
void WriteSkinnedHumanIk(const std::string& path) {
  const Skeleton humanik = Builtin("humanik");
  const size_t n = humanik.size();
  const RestPose rest = ComputeRestPose(humanik);
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "gltf_writer_test";
  m.buffers.emplace_back();
  m.extensionsUsed = {"KHR_materials_emissive_strength"};

  std::vector<glm::dmat4> bind(n), posed(n);
  for (size_t j = 0; j < n; ++j) {
    bind[j] = Rigid(rest.world_rotation[j], rest.world_position[j] / 100.0);
    const Joint& joint = humanik[j];
    glm::dquat local = ToGlmD(joint.rest_rotation);
    if (joint.name == "LeftArm" || joint.name == "RightArm") local = local * glm::angleAxis(0.7, glm::dvec3(0, 0, 1));
    const glm::dvec3 offset = glm::dvec3(joint.offset) / 100.0 + (joint.name == "LeftForeArm" ? glm::dvec3(0.03, 0, 0) : glm::dvec3(0));
    const glm::dmat4 l = Rigid(local, offset);
    posed[j] = joint.parent == kNoParent ? l : posed[joint.parent] * l;
  }
  // Nodes: 0 Armature, 1 + j the joints, 1 + n the node between Spine1 and Spine2, 2 + n the mesh's.
  m.nodes.resize(n + 3);
  tinygltf::Node& armature = m.nodes[0];
  armature.name = "Armature";
  const glm::dmat4 armature_world = glm::scale(Rigid(glm::angleAxis(glm::radians(90.0), glm::dvec3(1, 0, 0)), glm::dvec3(0, 0, 0.1)),
                                               glm::dvec3(0.5));
  SetTrs(armature, armature_world);
  const int spine1 = humanik.Find("Spine1"), spine2 = humanik.Find("Spine2");
  const glm::dmat4 between_local = Rigid(glm::angleAxis(0.25, glm::dvec3(0, 0, 1)), glm::dvec3(0.03, 0.01, 0));
  tinygltf::Node& between = m.nodes[1 + n];
  between.name = "Spine1 twist helper";
  SetTrs(between, between_local);
  m.nodes[1 + spine1].children.push_back(static_cast<int>(1 + n));
  for (size_t j = 0; j < n; ++j) {
    tinygltf::Node& node = m.nodes[1 + j];
    node.name = humanik[j].name;
    const int p = humanik[j].parent;
    glm::dmat4 parent_world = p == kNoParent ? armature_world : posed[p];
    if (static_cast<int>(j) == spine2) parent_world = posed[spine1] * between_local;
    SetTrs(node, glm::inverse(parent_world) * posed[j]);
    tinygltf::Node& parent_node = p == kNoParent ? m.nodes[0] : static_cast<int>(j) == spine2 ? m.nodes[1 + n] : m.nodes[1 + p];
    parent_node.children.push_back(static_cast<int>(1 + j));
  }
  tinygltf::Node& body = m.nodes[2 + n];
  body.name = "Body";
  body.mesh = 0;
  body.skin = 0;
  body.extras = tinygltf::Value(tinygltf::Value::Object{{"note", tinygltf::Value(std::string("kept"))}});
  tinygltf::Scene scene;
  scene.nodes = {0, static_cast<int>(2 + n)};
  m.scenes.push_back(scene);
  m.defaultScene = 0;

  // The mesh: a triangle at each joint's bind position, weighted to it alone.
  std::vector<float> positions;
  std::vector<uint8_t> joints;
  std::vector<float> weights;
  std::vector<uint16_t> indices;
  glm::dvec3 low(1e9), high(-1e9);
  for (size_t j = 0; j < n; ++j) {
    const glm::dvec3 p(bind[j][3]);
    for (const glm::dvec3& corner : {p, p + glm::dvec3(0.02, 0, 0), p + glm::dvec3(0, 0.02, 0)}) {
      for (int k = 0; k < 3; ++k) {
        positions.push_back(static_cast<float>(corner[k]));
        low[k] = std::min(low[k], static_cast<double>(static_cast<float>(corner[k])));
        high[k] = std::max(high[k], static_cast<double>(static_cast<float>(corner[k])));
      }
      joints.insert(joints.end(), {static_cast<uint8_t>(j), 0, 0, 0});
      weights.insert(weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
      indices.push_back(static_cast<uint16_t>(indices.size()));
    }
  }
  tinygltf::Primitive primitive;
  primitive.attributes["POSITION"] = AddAccessorOf(m, AddView(m, positions.data(), positions.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                                                   TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, positions.size() / 3);
  m.accessors.back().minValues = {low.x, low.y, low.z};
  m.accessors.back().maxValues = {high.x, high.y, high.z};
  primitive.attributes["JOINTS_0"] = AddAccessorOf(m, AddView(m, joints.data(), joints.size(), TINYGLTF_TARGET_ARRAY_BUFFER),
                                                   TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, joints.size() / 4);
  primitive.attributes["WEIGHTS_0"] = AddAccessorOf(m, AddView(m, weights.data(), weights.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                                                    TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, weights.size() / 4);
  primitive.indices = AddAccessorOf(m, AddView(m, indices.data(), indices.size() * 2, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                                    TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR, indices.size());
  primitive.material = 0;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  tinygltf::Mesh mesh;
  mesh.name = "Body";
  mesh.primitives.push_back(primitive);
  m.meshes.push_back(mesh);

  tinygltf::Skin skin;
  skin.name = "HumanIK";
  std::vector<float> inverse_bind;
  for (size_t j = 0; j < n; ++j) {
    skin.joints.push_back(static_cast<int>(1 + j));
    const glm::mat4 ibm(glm::inverse(bind[j]));
    inverse_bind.insert(inverse_bind.end(), glm::value_ptr(ibm), glm::value_ptr(ibm) + 16);
  }
  skin.inverseBindMatrices = AddAccessorOf(m, AddView(m, inverse_bind.data(), inverse_bind.size() * 4),
                                           TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, n);
  m.skins.push_back(skin);

  tinygltf::Image image;
  image.name = "pixel";
  image.mimeType = "image/png";
  image.bufferView = AddView(m, kPixelPng.data(), kPixelPng.size());
  m.images.push_back(image);
  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  m.samplers.push_back(sampler);
  tinygltf::Texture texture;
  texture.source = 0;
  texture.sampler = 0;
  m.textures.push_back(texture);
  tinygltf::Material material;
  material.name = "Skin";
  material.pbrMetallicRoughness.baseColorFactor = {0.8, 0.6, 0.5, 1.0};
  material.pbrMetallicRoughness.baseColorTexture.index = 0;
  material.extensions["KHR_materials_emissive_strength"] =
      tinygltf::Value(tinygltf::Value::Object{{"emissiveStrength", tinygltf::Value(2.0)}});
  m.materials.push_back(material);

  // The file's own animation: LeftArm's node swinging 10 degrees about X over a second.
  const float times[2] = {0.0f, 1.0f};
  const tinygltf::Node& arm = m.nodes[1 + humanik.Find("LeftArm")];
  const glm::dquat a(arm.rotation[3], arm.rotation[0], arm.rotation[1], arm.rotation[2]);
  const glm::dquat b = a * glm::angleAxis(glm::radians(10.0), glm::dvec3(1, 0, 0));
  const float values[8] = {float(a.x), float(a.y), float(a.z), float(a.w), float(b.x), float(b.y), float(b.z), float(b.w)};
  tinygltf::Animation idle;
  idle.name = "idle";
  tinygltf::AnimationSampler s;
  s.input = AddAccessorOf(m, AddView(m, times, sizeof times), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, 2);
  m.accessors.back().minValues = {0.0};
  m.accessors.back().maxValues = {1.0};
  s.output = AddAccessorOf(m, AddView(m, values, sizeof values), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, 2);
  idle.samplers.push_back(s);
  tinygltf::AnimationChannel channel;
  channel.sampler = 0;
  channel.target_node = 1 + humanik.Find("LeftArm");
  channel.target_path = "rotation";
  idle.channels.push_back(channel);
  m.animations.push_back(idle);

  tinygltf::TinyGLTF writer;
  std::ofstream out(path, std::ios::binary);
  const bool binary = !path.ends_with(".gltf");
  ASSERT_TRUE(writer.WriteGltfSceneToStream(&m, out, !binary, binary));
}

struct SceneCounts {
  std::vector<unsigned> vertices, bones;
  std::vector<std::string> materials;
  unsigned animations = 0;
};
SceneCounts Count(const std::string& path) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path, 0);
  EXPECT_NE(scene, nullptr) << path << ": " << importer.GetErrorString();
  SceneCounts counts;
  if (scene == nullptr) return counts;
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    counts.vertices.push_back(scene->mMeshes[i]->mNumVertices);
    counts.bones.push_back(scene->mMeshes[i]->mNumBones);
  }
  for (unsigned i = 0; i < scene->mNumMaterials; ++i) counts.materials.push_back(scene->mMaterials[i]->GetName().C_Str());
  counts.animations = scene->mNumAnimations;
  return counts;
}

// The file's nodes, posed by the new animation at every `every`-th key, put each joint where the
// skeleton's frames are: the convention the writer and the reader share (gltf_writer.h).
void ExpectNodesFollowTheSkeleton(const tinygltf::Model& m, int animation, const Skeleton& skeleton, const Motion& motion,
                                  size_t every) {
  std::vector<int> node(skeleton.size());
  for (size_t j = 0; j < skeleton.size(); ++j) {
    node[j] = FindNodeIndex(m, skeleton[j].name);
    ASSERT_GE(node[j], 0) << skeleton[j].name;
  }
  for (size_t f = 0; f < motion.frame_count(); f += every) {
    const std::vector<glm::dmat4> world = PosedWorlds(m, animation, f);
    const Posed want = Pose(skeleton, motion, f);
    for (size_t j = 0; j < skeleton.size(); ++j) {
      ASSERT_TRUE(test::RotationNear(RotationOf(world[node[j]]), want.rotation[j], 2e-5)) << skeleton[j].name << " frame " << f;
      ASSERT_LT(glm::length(glm::dvec3(world[node[j]][3]) - want.position[j]), 1e-5) << skeleton[j].name << " frame " << f;
    }
  }
}

TEST(GltfWriter, RetargetIntoASkinnedCharacterKeepsItsMeshMaterialsSkinAndImages) {
  const std::string base = TempPath("skinned_humanik.glb");
  WriteSkinnedHumanIk(base);
  Result<CharacterFile> character = LoadCharacter(base, SkeletonOnly());
  ASSERT_TRUE(character.ok()) << character.message();
  ASSERT_EQ(character->format, "gltf");
  const Retargeted c = RetargetCmuOnto(character->skeleton);

  for (const char* name : {"out.glb", "out.gltf"}) {
    SCOPED_TRACE(name);
    const std::string path = TempPath(name);
    GltfWriteOptions options;
    options.base_file = base;
    options.animation_name = "01_01";
    Result<GltfReport> report = SaveGltf(path, c.target, &c.motion, options);
    ASSERT_TRUE(report.ok()) << report.message();
    EXPECT_TRUE(report->warnings.empty()) << report->warnings.front();
    EXPECT_EQ(report->animated_nodes, c.target.size());

    // assimp finds what the original holds, and one more animation.
    const SceneCounts before = Count(base), after = Count(path);
    ASSERT_EQ(after.vertices.size(), 1u);
    EXPECT_EQ(after.vertices, before.vertices);
    EXPECT_EQ(after.vertices[0], 3 * c.target.size());
    EXPECT_EQ(after.bones, before.bones);
    EXPECT_EQ(after.bones[0], c.target.size());
    EXPECT_EQ(after.materials, before.materials);
    EXPECT_NE(std::find(after.materials.begin(), after.materials.end(), "Skin"), after.materials.end());
    EXPECT_EQ(after.animations, 2u);

    // TinyGLTF: the image's bytes, the extension, the extras and the old animation are as they were.
    std::string warnings;
    const tinygltf::Model m = LoadTiny(path, &warnings);
    EXPECT_EQ(warnings, "");
    const tinygltf::Model original = LoadTiny(base);
    ASSERT_EQ(m.images.size(), 1u);
    const tinygltf::BufferView& view = m.bufferViews[m.images[0].bufferView];
    EXPECT_EQ(m.images[0].mimeType, "image/png");
    EXPECT_EQ(std::vector<unsigned char>(m.buffers[view.buffer].data.begin() + static_cast<long>(view.byteOffset),
                                         m.buffers[view.buffer].data.begin() + static_cast<long>(view.byteOffset + view.byteLength)),
              kPixelPng);
    EXPECT_EQ(m.extensionsUsed, original.extensionsUsed);
    ASSERT_EQ(m.materials.size(), 1u);
    ASSERT_EQ(m.materials[0].extensions.count("KHR_materials_emissive_strength"), 1u);
    EXPECT_EQ(m.materials[0].extensions.at("KHR_materials_emissive_strength").Get("emissiveStrength").GetNumberAsDouble(), 2.0);
    EXPECT_EQ(m.nodes[FindNodeIndex(m, "Body")].extras.Get("note").Get<std::string>(), "kept");
    EXPECT_EQ(m.skins.size(), 1u);
    EXPECT_EQ(m.skins[0].joints, original.skins[0].joints);
    const int idle = FindAnimation(m, "idle");
    ASSERT_GE(idle, 0);
    EXPECT_EQ(Element(m, m.animations[idle].samplers[0].output, 1), Element(original, original.animations[0].samplers[0].output, 1));

    // The nodes play the retarget: posed, each joint's node is where the skeleton's frame is.
    const int animation = FindAnimation(m, "01_01");
    ASSERT_GE(animation, 0);
    ExpectNodesFollowTheSkeleton(m, animation, c.target, c.motion, 97);

    // And our reader reads the clip back as the motion written.
    LoadOptions clip;
    clip.clip = "01_01";
    Result<CharacterFile> back = LoadCharacter(path, clip);
    ASSERT_TRUE(back.ok()) << back.message();
    ASSERT_TRUE(back->motion.has_value());
    ASSERT_EQ(back->skeleton.size(), c.target.size());
    ASSERT_EQ(back->motion->frame_count(), c.motion.frame_count());
    // The reader samples at its own rate (120 Hz for CMU's 0.0083333 s frames), so the clip it reads is
    // the written one played at those times.
    const Played played(c.motion);
    for (size_t f = 0; f < c.motion.frame_count(); f += 11) {
      const double t = static_cast<double>(f) * back->motion->frame_time;
      for (size_t j = 0; j < c.target.size(); ++j) {
        ASSERT_EQ(back->skeleton[j].name, c.target[j].name);
        ASSERT_TRUE(test::RotationNear(ToGlmD(back->motion->Frame(f)[j]), played.Rotation(j, t), 1e-5)) << c.target[j].name << " frame " << f;
      }
      ASSERT_LT(glm::length(glm::dvec3(back->motion->root_positions[f]) - played.RootPosition(t)), 1e-5) << f;
    }
    std::remove(path.c_str());
  }
  std::remove(base.c_str());
}

// A motion on any skeleton: each joint swinging about its own axis, root moving along X.
Motion Swing(const Skeleton& skeleton, size_t frames) {
  Motion motion;
  motion.joint_count = skeleton.size();
  motion.frame_time = 1.0 / 30.0;
  for (size_t f = 0; f < frames; ++f) {
    for (size_t j = 0; j < skeleton.size(); ++j) {
      const double angle = 0.5 * std::sin(0.1 * static_cast<double>(f) + static_cast<double>(j));
      const glm::dvec3 axis = glm::normalize(glm::dvec3(1.0, static_cast<double>(j % 3), 0.5));
      motion.rotations.push_back(FromGlm(ToGlmD(skeleton[j].rest_rotation) * glm::angleAxis(angle, axis)));
    }
    motion.root_positions.push_back(skeleton[0].offset + Vec3(0.01f * static_cast<float>(f), 0, 0));
  }
  return motion;
}

TEST(GltfWriter, ExtensionsAndExtrasAreWrittenBackAsTheFileHasThem) {
  // What TinyGLTF's model cannot hold (empty arrays and objects, null, integers past 32 bits; VRM 0.x
  // files have empty arrays) is put into the file's JSON by hand: the output must keep it as it is.
  const std::string base = TempPath("extensions.gltf");
  WriteSkinnedHumanIk(base);
  Result<std::string> text = ReadFile(base);
  ASSERT_TRUE(text.ok());
  const std::string top = R"("extensions":{"ANIMERA_test":{"materialProperties":[],"blendShapeMaster":{"blendShapeGroups":[]},"id":12345678901234,"none":null,"pi":3.14159265358979}},)";
  const std::string extras = R"("extras":{"empty":[],"nothing":null,"nested":{"a":{}}},)";
  std::string edited = *text;
  edited.insert(edited.find('{') + 1, top);
  const size_t body = edited.find("\"name\": \"Body\"");
  ASSERT_NE(body, std::string::npos);
  edited.insert(body, extras);
  ASSERT_TRUE(WriteFile(base, edited).ok());
  Result<CharacterFile> character = LoadCharacter(base, SkeletonOnly());
  ASSERT_TRUE(character.ok()) << character.message();
  const Motion motion = Swing(character->skeleton, 3);
  GltfWriteOptions options;
  options.base_file = base;
  Result<GltfBytes> bytes = FormatGltf(character->skeleton, &motion, options);
  ASSERT_TRUE(bytes.ok()) << bytes.message();
  uint32_t length = 0;
  std::memcpy(&length, bytes->bytes.data() + 12, 4);
  const std::string json = bytes->bytes.substr(20, length);
  EXPECT_NE(json.find(top), std::string::npos) << json.substr(0, 300);
  EXPECT_NE(json.find(extras), std::string::npos);
  std::remove(base.c_str());
}

TEST(GltfWriter, ABaseFileNestedTooDeepIsRefusedNamingIt) {
  // The JSON is written back recursively, so a member nested deeper than 512 is refused, not followed.
  const std::string base = TempPath("deep.gltf");
  WriteSkinnedHumanIk(base);
  Result<std::string> text = ReadFile(base);
  ASSERT_TRUE(text.ok());
  Result<CharacterFile> character = LoadCharacter(base, SkeletonOnly());
  ASSERT_TRUE(character.ok()) << character.message();
  GltfWriteOptions options;
  options.base_file = base;
  for (const int depth : {500, 600}) {
    std::string edited = *text;
    edited.insert(edited.find('{') + 1, "\"deep\":" + std::string(static_cast<size_t>(depth), '[') +
                                            std::string(static_cast<size_t>(depth), ']') + ",");
    ASSERT_TRUE(WriteFile(base, edited).ok());
    Result<GltfBytes> bytes = FormatGltf(character->skeleton, nullptr, options);
    if (depth == 500) {
      EXPECT_TRUE(bytes.ok()) << bytes.message();
    } else {
      ASSERT_FALSE(bytes.ok());
      EXPECT_EQ(bytes.message(), base + ": its JSON is nested more than 512 deep");
    }
  }
  std::remove(base.c_str());
}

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

TEST(GltfWriter, AllocatesNothingPerKey) {
  // The keys are written into a buffer sized once: a clip 500 times as long allocates as often.
  const std::string base = TempPath("allocations.glb");
  WriteSkinnedHumanIk(base);
  Result<CharacterFile> character = LoadCharacter(base, SkeletonOnly());
  ASSERT_TRUE(character.ok()) << character.message();
  for (const bool into_file : {false, true}) {
    for (const GltfContainer container : {GltfContainer::kBinary, GltfContainer::kJson}) {
      SCOPED_TRACE(std::string(into_file ? "into a file, " : "skeleton alone, ") + (container == GltfContainer::kJson ? ".gltf" : ".glb"));
      GltfWriteOptions options;
      options.container = container;
      if (into_file) options.base_file = base;
      const auto allocations = [&](size_t frames) {
        const Motion motion = Swing(character->skeleton, frames);
        const uint64_t before = test::Allocations();
        Result<GltfBytes> bytes = FormatGltf(character->skeleton, &motion, options);
        const uint64_t count = test::Allocations() - before;
        EXPECT_TRUE(bytes.ok());
        return count;
      };
      const uint64_t short_clip = allocations(10);
      EXPECT_GT(short_clip, 0u);  // the counter counts
      EXPECT_EQ(allocations(5000), short_clip);
    }
  }
  std::remove(base.c_str());
}

}  // namespace
}  // namespace animera
