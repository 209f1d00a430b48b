// SPDX-License-Identifier: MIT
//
// FBX characters through the registry (io/scene.h): assimp's own test models, the FBX Blender writes from
// the Castle Game Engine avatar against the glTF it came from, a hand-written rig with pivots and pre/post
// rotations (tools/make_test_fbx.py), takes sampled into clips, and broken files. The expected values come
// from assimp read again here (its keys, its glTF importer) or from the FBX transform formula written out
// below, never from io/scene.cc.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <gtest/gtest.h>

#include "base/text_reader.h"
#include "io/fbx_budget.h"
#include "io/formats.h"
#include "io/scene.h"
#include "math/axes.h"
#include "rig/skeleton.h"
#include "test_support.h"

// assimp 5.2's ASCII FBX parser leaks what it had parsed when a file ends early (a cut file, one
// FbxBroken.ATruncatedFileIsAnErrorNamingIt reads; a program of five lines calling Importer::ReadFileFromMemory
// shows the same). The leak is assimp's own, allocated and lost inside libassimp, so under the sanitizer
// build this test binary tells LeakSanitizer to ignore leaks allocated there, and only there.
#if defined(__SANITIZE_ADDRESS__)
extern "C" const char* __lsan_default_suppressions() { return "leak:libassimp.so\n"; }
#endif

namespace animera {
namespace {

using glm::dmat3;
using glm::dmat4;
using glm::dquat;
using glm::dvec3;
using test::RotationNear;
using test::TestData;

constexpr double kPi = 3.14159265358979323846;
// glTF's axes: Y up, the front of the asset faces +Z, right-handed, metres.
constexpr AxisConvention kGltfAxes{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 1.0};

// --- Files ---------------------------------------------------------------------------------------------

std::filesystem::path AssimpFbxDir() { return std::filesystem::path(ANIMERA_CAPTURE_DIR).parent_path() / "FBX"; }

std::string AssimpFbx(const std::string& name) {
  const std::string path = (AssimpFbxDir() / name).string();
  if (!std::filesystem::exists(path)) ADD_FAILURE() << path << " is missing: install Debian's assimp-testmodels";
  return path;
}

std::string AvatarGltf() {
  const std::string path = "/usr/share/doc/castle-game-engine-doc/examples/fps_game/data/avatar/avatar.gltf";
  if (!std::filesystem::exists(path)) ADD_FAILURE() << path << " is missing: install Debian's castle-game-engine-doc";
  return path;
}

std::string Avatar() { return TestData("characters/avatar.fbx"); }
std::string Pivots() { return TestData("characters/pivots.fbx"); }
std::string PivotsTakeOnly() { return TestData("characters/pivots_take_only.fbx"); }

::testing::AssertionResult Mentions(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << part << "\"";
}

std::string AllWarnings(const CharacterFile& file) {
  std::string all;
  for (const std::string& w : file.warnings) all += w + "\n";
  return all;
}

// --- What every skeleton read from FBX must be ---------------------------------------------------------------

void ExpectWellFormed(const Skeleton& skeleton) {
  ASSERT_FALSE(skeleton.empty());
  EXPECT_EQ(skeleton[0].parent, kNoParent);
  for (size_t i = 0; i < skeleton.size(); ++i) {
    const Joint& j = skeleton[i];
    SCOPED_TRACE(j.name);
    EXPECT_EQ(j.name.find("$AssimpFbx$"), std::string::npos);
    if (i > 0) {
      EXPECT_GE(j.parent, 0);
      EXPECT_LT(j.parent, static_cast<int>(i)) << "parents come first";
    }
    EXPECT_TRUE(std::isfinite(j.offset.x) && std::isfinite(j.offset.y) && std::isfinite(j.offset.z));
    EXPECT_TRUE(IsFinite(j.rest_rotation));
    EXPECT_NEAR(Norm(j.rest_rotation), 1.0, 1e-6);
  }
}

void ExpectMotionShape(const CharacterFile& file, size_t frames, double fps) {
  ASSERT_TRUE(file.motion.has_value());
  const Motion& m = *file.motion;
  EXPECT_EQ(m.joint_count, file.skeleton.size());
  EXPECT_EQ(m.frame_count(), frames);
  EXPECT_EQ(m.rotations.size(), frames * file.skeleton.size());
  EXPECT_NEAR(m.frame_time, 1.0 / fps, 1e-12);
  for (const Quat& q : m.rotations) {
    ASSERT_TRUE(IsFinite(q));
    ASSERT_NEAR(Norm(q), 1.0, 1e-5);
  }
}

// World rotations of one frame of a clip, root first.
std::vector<dquat> FrameWorld(const Skeleton& skeleton, const Motion& motion, size_t frame) {
  std::vector<dquat> world(skeleton.size());
  for (size_t j = 0; j < skeleton.size(); ++j) {
    const dquat local = ToGlmD(motion.Frame(frame)[j]);
    world[j] = skeleton[j].parent == kNoParent ? local : world[skeleton[j].parent] * local;
  }
  return world;
}

// --- assimp, read again --------------------------------------------------------------------------------------

dmat4 FromAi(const aiMatrix4x4& m) {
  dmat4 r(1.0);
  for (int row = 0; row < 4; ++row) {
    for (int col = 0; col < 4; ++col) r[col][row] = m[row][col];
  }
  return r;
}
dquat FromAi(const aiQuaternion& q) { return glm::normalize(dquat(q.w, q.x, q.y, q.z)); }
dvec3 FromAi(const aiVector3D& v) { return dvec3(v.x, v.y, v.z); }

dmat4 WorldOf(const aiNode* node) {
  dmat4 m(1.0);
  for (; node != nullptr; node = node->mParent) m = FromAi(node->mTransformation) * m;
  return m;
}

const aiNode* NodeHoldingMesh(const aiNode* node, unsigned mesh) {
  for (unsigned i = 0; i < node->mNumMeshes; ++i) {
    if (node->mMeshes[i] == mesh) return node;
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) {
    if (const aiNode* found = NodeHoldingMesh(node->mChildren[c], mesh)) return found;
  }
  return nullptr;
}

// The rotation of a matrix with its (uniform) scale divided out.
dquat RotationOf(const dmat4& m) {
  dmat3 a(m);
  for (int c = 0; c < 3; ++c) a[c] = glm::normalize(a[c]);
  return glm::normalize(glm::quat_cast(a));
}

// Bind-pose world transforms of every bone, by name: the world of the node that holds the mesh times the
// inverse of the bone's offset matrix (what a renderer skins with).
std::map<std::string, dmat4> BindPose(const aiScene& scene) {
  std::map<std::string, dmat4> bind;
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const dmat4 mesh_world = WorldOf(NodeHoldingMesh(scene.mRootNode, m));
    for (unsigned b = 0; b < scene.mMeshes[m]->mNumBones; ++b) {
      const aiBone* bone = scene.mMeshes[m]->mBones[b];
      bind.emplace(bone->mName.C_Str(), mesh_world * glm::inverse(FromAi(bone->mOffsetMatrix)));
    }
  }
  return bind;
}

const aiNodeAnim* ChannelNamed(const aiAnimation& take, const std::string& name) {
  for (unsigned c = 0; c < take.mNumChannels; ++c) {
    if (name == take.mChannels[c]->mNodeName.C_Str()) return take.mChannels[c];
  }
  return nullptr;
}

// A channel's transform at `ticks`: lerp and slerp between its keys, held before the first and after the
// last.
template <class Key, class Value, class Mix>
Value SampleKeys(const Key* keys, unsigned count, double ticks, Mix mix) {
  if (count == 1 || ticks <= keys[0].mTime) return Value(FromAi(keys[0].mValue));
  for (unsigned k = 0; k + 1 < count; ++k) {
    if (ticks <= keys[k + 1].mTime) {
      const double f = (ticks - keys[k].mTime) / (keys[k + 1].mTime - keys[k].mTime);
      return mix(Value(FromAi(keys[k].mValue)), Value(FromAi(keys[k + 1].mValue)), f);
    }
  }
  return Value(FromAi(keys[count - 1].mValue));
}

dmat4 ChannelAt(const aiNodeAnim& c, double ticks) {
  const auto lerp = [](const dvec3& a, const dvec3& b, double f) { return a + (b - a) * f; };
  const auto slerp = [](const dquat& a, const dquat& b, double f) {
    return glm::slerp(a, glm::dot(a, b) < 0 ? -b : b, f);
  };
  const dvec3 t = SampleKeys<aiVectorKey, dvec3>(c.mPositionKeys, c.mNumPositionKeys, ticks, lerp);
  const dquat r = SampleKeys<aiQuatKey, dquat>(c.mRotationKeys, c.mNumRotationKeys, ticks, slerp);
  const dvec3 s = SampleKeys<aiVectorKey, dvec3>(c.mScalingKeys, c.mNumScalingKeys, ticks, lerp);
  return glm::translate(dmat4(1.0), t) * glm::mat4_cast(r) * glm::scale(dmat4(1.0), s);
}

// For a file without helper nodes (Blender's): every joint's local rotation at every frame that holds a
// rotation key equals that key, and the root's world transform equals the product of the channels (or
// node transforms) from the scene root down, at every frame.
void ExpectTakeMatchesAssimpKeys(const std::string& path, const CharacterFile& file, unsigned take_index) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path, 0);
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  ASSERT_LT(take_index, scene->mNumAnimations);
  const aiAnimation& take = *scene->mAnimations[take_index];
  ASSERT_EQ(file.clips.at(take_index), take.mName.C_Str());
  const Skeleton& skeleton = file.skeleton;
  const Motion& motion = *file.motion;
  // The clip's frame rate is the take's.
  EXPECT_NEAR(motion.frame_time, 1.0 / take.mTicksPerSecond, 1e-12);

  size_t keys_checked = 0;
  for (size_t j = 1; j < skeleton.size(); ++j) {
    const aiNodeAnim* channel = ChannelNamed(take, skeleton[j].name);
    if (channel == nullptr) continue;
    for (unsigned k = 0; k < channel->mNumRotationKeys; ++k) {
      const double frame = channel->mRotationKeys[k].mTime;  // ticks are frames
      if (frame != std::floor(frame) || frame >= static_cast<double>(motion.frame_count())) continue;
      EXPECT_TRUE(RotationNear(ToGlmD(motion.Frame(static_cast<size_t>(frame))[j]), FromAi(channel->mRotationKeys[k].mValue),
                               1e-5))
          << skeleton[j].name << " key " << k << " (frame " << frame << ")";
      ++keys_checked;
    }
  }
  EXPECT_GT(keys_checked, 10u);

  // The root, with everything above it (Blender's armature object) folded in.
  const aiNode* root = scene->mRootNode->FindNode(skeleton[0].name.c_str());
  ASSERT_NE(root, nullptr);
  for (size_t f = 0; f < motion.frame_count(); ++f) {
    dmat4 world(1.0);
    for (const aiNode* n = root; n != nullptr; n = n->mParent) {
      const aiNodeAnim* c = ChannelNamed(take, n->mName.C_Str());
      world = (c != nullptr ? ChannelAt(*c, static_cast<double>(f)) : FromAi(n->mTransformation)) * world;
    }
    EXPECT_TRUE(RotationNear(ToGlmD(motion.Frame(f)[0]), RotationOf(world), 1e-5)) << "root, frame " << f;
    const dvec3 position = dvec3(world[3]);
    EXPECT_LT(glm::length(dvec3(motion.root_positions[f]) - position), 1e-4 * std::max(1.0, glm::length(position)))
        << "root, frame " << f;
  }
}

// --- Recognising FBX ---------------------------------------------------------------------------------------

TEST(FbxRecognise, BinaryAndAsciiHeaders) {
  EXPECT_TRUE(IsFbx(std::string("Kaydara FBX Binary  \0\x1a\0", 23)));
  EXPECT_TRUE(IsFbx("; FBX 7.4.0 project file\n; ---\nFBXHeaderExtension:  {\n"));
  EXPECT_TRUE(IsFbx("\xEF\xBB\xBF\r\n; FBX 6.1.0 project file\n"));
  EXPECT_TRUE(IsFbx("; written by hand\n\nFBXHeaderExtension:  {\n\tFBXVersion: 7400\n}\n"));
  EXPECT_TRUE(IsFbx("FBXHeaderExtension:  {\n"));
  EXPECT_FALSE(IsFbx("Kaydara FBX Binary"));  // the magic is 21 bytes, with its two spaces and NUL
  EXPECT_FALSE(IsFbx("HIERARCHY\nROOT Hips\n"));
  EXPECT_FALSE(IsFbx("{\"asset\": {\"version\": \"2.0\"}} ; FBX"));
  EXPECT_FALSE(IsFbx("; a comment\njoint Hips - offset 0 0 0\nFBXHeaderExtension"));
  EXPECT_FALSE(IsFbx(""));
}

TEST(FbxRecognise, TheRegistryPicksFbxByContentWhateverTheName) {
  Result<std::string> bytes = ReadFile(Pivots());
  ASSERT_TRUE(bytes) << bytes.message();
  Result<CharacterFile> file = ParseCharacter(*bytes, "rig.txt", SkeletonOnly());
  ASSERT_TRUE(file) << file.message();
  EXPECT_EQ(file->format, "fbx");
  EXPECT_EQ(file->skeleton.size(), 4u);
  EXPECT_FALSE(file->motion.has_value());
  EXPECT_EQ(file->clips, (std::vector<std::string>{"Wave", "Still"}));
}

// --- assimp's test models --------------------------------------------------------------------------------------

TEST(FbxAssimpModels, HuesitosIsABlenderArmatureWithOneTake) {
  const std::string path = AssimpFbx("huesitos.fbx");
  Result<CharacterFile> file = LoadCharacter(path);
  ASSERT_TRUE(file) << file.message();
  EXPECT_EQ(file->format, "fbx");
  ExpectWellFormed(file->skeleton);
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 9u);
  // The armature object (scale 100, turned to Y up) is folded into the top bone.
  EXPECT_EQ(s[0].name, "Bone");
  EXPECT_EQ(s.Find("Armature"), -1);
  EXPECT_EQ(s.axes(), (AxisConvention{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 100.0}));
  // Offsets are in centimetres: Bone.001 is 0.705 Blender units (metres) above Bone.
  EXPECT_NEAR(s[s.Find("Bone.001")].offset.y, 70.501, 1e-3);
  // Blender's leaf bones ("Bone.006_end") are end sites, not joints.
  EXPECT_EQ(s.Find("Bone.006_end"), -1);
  EXPECT_TRUE(s[s.Find("Bone.006")].end_site.has_value());
  EXPECT_TRUE(s[s.Find("Bone.008")].end_site.has_value());
  EXPECT_EQ(file->clips, (std::vector<std::string>{"Armature|Action"}));
  ExpectMotionShape(*file, 40, 25.0);
  ExpectTakeMatchesAssimpKeys(path, *file, 0);
}

TEST(FbxAssimpModels, AnimationWithSkeletonHasTwoTopBonesUnderTheArmature) {
  const std::string path = AssimpFbx("animation_with_skeleton.fbx");
  Result<CharacterFile> file = LoadCharacter(path);
  ASSERT_TRUE(file) << file.message();
  ExpectWellFormed(file->skeleton);
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 15u);
  // Two chains (Bone..., Bone.007...): their common ancestor, Blender's armature object, is the root.
  EXPECT_EQ(s[0].name, "Armature");
  EXPECT_EQ(s[s.Find("Bone")].parent, 0);
  EXPECT_EQ(s[s.Find("Bone.007")].parent, 0);
  // Its one take was saved with Bone.005 posed: the rest pose is the bind pose, and the warning says so.
  EXPECT_TRUE(Mentions(AllWarnings(*file), "node pose differs from the bind pose at 1 joint (Bone.005)"));
  EXPECT_EQ(file->clips, (std::vector<std::string>{"Armature|ArmatureAction"}));
  ExpectMotionShape(*file, 21, 24.0);
  ExpectTakeMatchesAssimpKeys(path, *file, 0);
}

TEST(FbxAssimpModels, EveryFileLoadsOrSaysWhyNamingIt) {
  std::vector<std::string> loaded;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(AssimpFbxDir())) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (!entry.is_regular_file() || ext != ".fbx") continue;
    const std::string path = entry.path().string();
    SCOPED_TRACE(path);
    Result<CharacterFile> file = LoadCharacter(path);
    if (file) {
      ExpectWellFormed(file->skeleton);
      loaded.push_back(entry.path().filename().string());
    } else {
      EXPECT_EQ(file.message().rfind(path + ": ", 0), 0u) << file.message();
    }
  }
  std::sort(loaded.begin(), loaded.end());
  EXPECT_EQ(loaded, (std::vector<std::string>{"animation_with_skeleton.fbx", "huesitos.fbx"}));
}

TEST(FbxAssimpModels, ASceneWithoutBonesOrTakesIsNoCharacter) {
  const std::string path = AssimpFbx("spider.fbx");
  Result<CharacterFile> file = LoadCharacter(path);
  ASSERT_FALSE(file);
  EXPECT_TRUE(Mentions(file.message(), path + ": no skeleton"));
  EXPECT_TRUE(Mentions(file.message(), "19 meshes, 0 takes"));
}

TEST(FbxAssimpModels, AFileAssimpCannotReadSaysSo) {
  const std::string path = AssimpFbx("transparentTest.fbx");
  Result<CharacterFile> file = LoadCharacter(path);
  ASSERT_FALSE(file);
  EXPECT_TRUE(Mentions(file.message(), path + ": assimp cannot read it as FBX: "));
}

// --- The hand-written rig: pivots, pre and post rotations, a scaled parent, Z up, inches ---------------------------
// The same nodes as tools/make_test_fbx.py, and the FBX SDK's formula for a node's local transform:
//   T * Roff * Rp * Rpre * R * Rpost^-1 * Rp^-1 * Soff * Sp * S * Sp^-1,
// with R in the node's rotation order and Rpre, Rpost always XYZ (X applied first).

struct FbxNode {
  std::string name;
  int parent;
  dvec3 t{0.0}, r{0.0}, s{1.0};
  std::string order = "XYZ";
  dvec3 pre{0.0}, post{0.0}, roff{0.0}, rpivot{0.0}, soff{0.0}, spivot{0.0};
};

dmat4 Euler(const dvec3& degrees, const std::string& order) {
  dmat4 m(1.0);
  for (char axis : order) {
    dvec3 unit(0.0);
    unit[axis - 'X'] = 1;
    m = glm::rotate(dmat4(1.0), degrees[axis - 'X'] * kPi / 180, unit) * m;
  }
  return m;
}

dmat4 FbxLocal(const FbxNode& n) {
  const auto tr = [](const dvec3& v) { return glm::translate(dmat4(1.0), v); };
  return tr(n.t) * tr(n.roff) * tr(n.rpivot) * Euler(n.pre, "XYZ") * Euler(n.r, n.order) *
         glm::inverse(Euler(n.post, "XYZ")) * tr(-n.rpivot) * tr(n.soff) * tr(n.spivot) * glm::scale(dmat4(1.0), n.s) *
         tr(-n.spivot);
}

struct PivotRig {
  std::vector<FbxNode> nodes;

  PivotRig() {
    nodes.push_back({"Rig", -1, {0, 0, 0}, {90, 0, 0}, {2, 2, 2}});
    FbxNode hips{"Hips", 0, {0, 40, 0}, {0, 30, 0}};
    hips.pre = {-90, 0, 0};
    FbxNode spine{"Spine", 1, {0, 0, 10}, {10, 0, 0}};
    spine.pre = {0, 0, 90};
    spine.post = {0, 45, 0};
    spine.roff = {1, 2, 3};
    spine.rpivot = {0.5, -1, 0.25};
    spine.soff = {0.25, 0, 0};
    spine.spivot = {0.1, 0.2, 0.3};
    FbxNode head{"Head", 2, {12, 0, 0}, {5, 10, 15}};
    head.order = "ZYX";
    head.pre = {0, 0, -90};
    FbxNode arm{"Arm", 2, {10, 2, 0}};
    arm.pre = {0, 0, -60};
    arm.post = {30, 0, 0};
    nodes.insert(nodes.end(), {hips, spine, head, arm});
  }

  FbxNode& operator[](const std::string& name) {
    return *std::find_if(nodes.begin(), nodes.end(), [&](const FbxNode& n) { return n.name == name; });
  }

  dmat4 World(const std::string& name) {
    const FbxNode& n = (*this)[name];
    return n.parent < 0 ? FbxLocal(n) : World(nodes[n.parent].name) * FbxLocal(n);
  }

  // The take "Wave" at `seconds`: Hips rises 40 -> 50, Spine turns about X 10 -> 40, Arm about Z 0 -> 30
  // -> 90 (keys at 0, 0.5 and 1 s).
  void Wave(double seconds) {
    (*this)["Hips"].t.y = 40 + 10 * seconds;
    (*this)["Spine"].r.x = 10 + 30 * seconds;
    (*this)["Arm"].r.z = seconds <= 0.5 ? 60 * seconds : 30 + 120 * (seconds - 0.5);
  }
};

void ExpectRestIsTheFbxFormula(const Skeleton& s, const std::vector<std::string>& joints) {
  PivotRig rig;
  const RestPose rest = ComputeRestPose(s);
  ASSERT_EQ(s.size(), joints.size());
  for (size_t j = 0; j < joints.size(); ++j) {
    SCOPED_TRACE(joints[j]);
    EXPECT_EQ(s[j].name, joints[j]);
    const dmat4 expected = rig.World(joints[j]);
    EXPECT_LT(glm::length(rest.world_position[j] - dvec3(expected[3])), 1e-4);
    EXPECT_TRUE(RotationNear(rest.world_rotation[j], RotationOf(expected), 1e-6));
  }
}

TEST(FbxPivots, RestTransformsAreTheFbxFormulaWithHelperNodesFolded) {
  Result<CharacterFile> file = LoadCharacter(Pivots());
  ASSERT_TRUE(file) << file.message();
  ExpectWellFormed(file->skeleton);
  // Z up, facing -Y, right-handed, inches: as GlobalSettings says, with the data left in those axes.
  EXPECT_EQ(file->skeleton.axes(), (AxisConvention{Axis::kPosZ, Axis::kNegY, Handedness::kRight, 100.0 / 2.54}));
  // The scaled "Rig" null above the one top bone is folded into it.
  ExpectRestIsTheFbxFormula(file->skeleton, {"Hips", "Spine", "Head", "Arm"});
  // The bind pose (the clusters' TransformLink, the FBX formula computed by the script) and the node pose
  // (assimp's helper nodes folded here) agree: no warning about them.
  EXPECT_FALSE(Mentions(AllWarnings(*file), "bind pose")) << AllWarnings(*file);
  // Head_end is Head's end site, 8 units along its Y, in world units (Rig scales by 2).
  const Joint& head = file->skeleton[file->skeleton.Find("Head")];
  ASSERT_TRUE(head.end_site.has_value());
  EXPECT_LT(glm::length(dvec3(*head.end_site) - dvec3(0, 16, 0)), 1e-4);
}

TEST(FbxPivots, TheTakeTurnsEveryJointAsTheFbxFormulaSays) {
  Result<CharacterFile> file = LoadCharacter(Pivots());
  ASSERT_TRUE(file) << file.message();
  ExpectMotionShape(*file, 31, 30.0);
  const Skeleton& s = file->skeleton;
  for (size_t f = 0; f < 31; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    PivotRig rig;
    rig.Wave(static_cast<double>(f) / 30.0);
    const std::vector<dquat> world = FrameWorld(s, *file->motion, f);
    for (size_t j = 0; j < s.size(); ++j) {
      // Arm turns through a pre and a post rotation (assimp's one-channel case), Spine through its pivot
      // chain (one channel per component), Head not at all.
      EXPECT_TRUE(RotationNear(world[j], RotationOf(rig.World(s[j].name)), 1e-5)) << s[j].name;
    }
    EXPECT_LT(glm::length(dvec3(file->motion->root_positions[f]) - dvec3(rig.World("Hips")[3])), 1e-4);
  }
  // Turning about a pivot moves Spine's origin, which a clip of rotations cannot hold.
  EXPECT_TRUE(Mentions(AllWarnings(*file), "take 'Wave': moves Spine away from the rest offset"));
}

TEST(FbxPivots, AClipIsPickedByName) {
  LoadOptions options;
  options.clip = "Still";
  Result<CharacterFile> file = LoadCharacter(Pivots(), options);
  ASSERT_TRUE(file) << file.message();
  ExpectMotionShape(*file, 1, 30.0);
  PivotRig rig;
  rig["Arm"].r.z = 20;
  const std::vector<dquat> world = FrameWorld(file->skeleton, *file->motion, 0);
  for (size_t j = 0; j < file->skeleton.size(); ++j) {
    EXPECT_TRUE(RotationNear(world[j], RotationOf(rig.World(file->skeleton[j].name)), 1e-5)) << file->skeleton[j].name;
  }

  options.clip = "Walk";
  Result<CharacterFile> missing = LoadCharacter(Pivots(), options);
  ASSERT_FALSE(missing);
  EXPECT_TRUE(Mentions(missing.message(), Pivots() + ": no take named 'Walk' (takes: 'Wave', 'Still')"));
}

TEST(FbxPivots, AnAnimationOnlyFileIsItsAnimatedNodes) {
  Result<CharacterFile> file = LoadCharacter(PivotsTakeOnly());
  ASSERT_TRUE(file) << file.message();
  ExpectWellFormed(file->skeleton);
  // No skin: the joints are the animated nodes (Hips, Spine, Arm) and the nodes between them; Head is
  // not animated and not between, so it is not a joint. The rest pose is the node pose.
  ExpectRestIsTheFbxFormula(file->skeleton, {"Hips", "Spine", "Arm"});
  ExpectMotionShape(*file, 31, 30.0);
  PivotRig rig;
  rig.Wave(1.0);
  const std::vector<dquat> world = FrameWorld(file->skeleton, *file->motion, 30);
  EXPECT_TRUE(RotationNear(world[2], RotationOf(rig.World("Arm")), 1e-5));
}

// --- The Blender FBX of the avatar and the glTF it was made from -----------------------------------------------

std::vector<std::string> JointNames(const Skeleton& s) {
  std::vector<std::string> names;
  for (const Joint& j : s.joints()) names.push_back(j.name);
  return names;
}

// Compares world rest transforms joint by joint (by name), both in glTF's axes.
void ExpectSameWorldRest(const Skeleton& fbx, const std::map<std::string, dmat4>& gltf_world, const AxisConvention& gltf_axes) {
  const AxisChange change = AxisChange::Between(fbx.axes(), gltf_axes);
  const RestPose rest = ComputeRestPose(fbx);
  size_t matched = 0;
  for (size_t j = 0; j < fbx.size(); ++j) {
    auto it = gltf_world.find(fbx[j].name);
    if (it == gltf_world.end()) continue;
    ++matched;
    SCOPED_TRACE(fbx[j].name);
    const dvec3 position = dvec3(change.Position(Vec3(rest.world_position[j])));
    EXPECT_LT(glm::length(position - dvec3(it->second[3])), 1e-5);
    const Quat rotation = change.Rotation(FromGlm(rest.world_rotation[j]));
    EXPECT_TRUE(RotationNear(ToGlmD(rotation), RotationOf(it->second), 1e-5));
  }
  EXPECT_EQ(matched, gltf_world.size());
}

TEST(FbxBlender, TheAvatarLoadsItsArmatureAndTakes) {
  Result<CharacterFile> file = LoadCharacter(Avatar());
  ASSERT_TRUE(file) << file.message();
  ExpectWellFormed(file->skeleton);
  const Skeleton& s = file->skeleton;
  EXPECT_EQ(JointNames(s), (std::vector<std::string>{"Corpse", "CorpseToNeck", "Neck", "CorpseToArm.L", "Arm1.L",
                                                       "Arm2.L", "CorpseToArm.R", "Arm1.R", "Arm2.R", "Corpse_L",
                                                       "Leg1.L", "Leg2.L", "Foot.L", "Corpse_R", "Leg1.R", "Leg2.R",
                                                       "Foot.R"}));
  // Blender writes Y up, facing +Z (its -Y), centimetres (the armature object scales by 100).
  EXPECT_EQ(s.axes(), (AxisConvention{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 100.0}));
  EXPECT_EQ(file->clips, (std::vector<std::string>{"Armature|bored_Armature", "Armature|crouch_Armature",
                                                    "Armature|idle_Armature", "Armature|run_Armature",
                                                    "Armature|walk_Armature"}));
  // The mesh object is called "Corpse" like the root bone; the bone is the joint.
  EXPECT_EQ(s[0].name, "Corpse");
  ExpectMotionShape(*file, 27, 25.0);  // "bored": 27 keys 0.04 s apart in the glTF
  ExpectTakeMatchesAssimpKeys(Avatar(), *file, 0);
}

TEST(FbxBlender, FbxAndGltfOfTheSameCharacterHaveEqualWorldRestTransforms) {
  // The glTF side read by assimp's glTF importer: each joint's bind pose, the inverse of its inverse bind
  // matrix (the mesh node sits at the origin).
  Assimp::Importer importer;
  const aiScene* gltf = importer.ReadFile(AvatarGltf(), 0);
  ASSERT_NE(gltf, nullptr) << importer.GetErrorString();
  const std::map<std::string, dmat4> bind = BindPose(*gltf);
  ASSERT_EQ(bind.size(), 17u);

  Result<CharacterFile> fbx = LoadCharacter(Avatar(), SkeletonOnly());
  ASSERT_TRUE(fbx) << fbx.message();
  ASSERT_EQ(fbx->skeleton.size(), 17u);  // Blender kept every name
  ExpectSameWorldRest(fbx->skeleton, bind, kGltfAxes);
}

TEST(FbxBlender, RestTransformsEqualWhatBlendersFbxImporterReads) {
  // tools/make_test_fbx.py read avatar.fbx back with Blender's FBX importer and wrote down each bone's
  // rest world transform in Blender's axes. Blender turns the whole armature into its axes and keeps each
  // bone's frame: positions change by the axis change, world rotations by the axis change on the left.
  Result<std::string> text = ReadFile(TestData("characters/avatar.blender.txt"));
  ASSERT_TRUE(text) << text.message();
  Result<CharacterFile> fbx = LoadCharacter(Avatar(), SkeletonOnly());
  ASSERT_TRUE(fbx) << fbx.message();
  const Skeleton& s = fbx->skeleton;
  Result<AxisConvention> blender = ParseAxisConvention("blender");
  ASSERT_TRUE(blender);
  const AxisChange change = AxisChange::Between(s.axes(), *blender);
  ASSERT_EQ(change.determinant, 1.0f);
  const dquat turn = glm::quat_cast(dmat3(change.orthogonal));
  const RestPose rest = ComputeRestPose(s);
  std::istringstream lines(*text);
  std::string line;
  size_t bones = 0;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string name;
    dvec3 position;
    dquat rotation;
    fields >> name >> position.x >> position.y >> position.z >> rotation.x >> rotation.y >> rotation.z >> rotation.w;
    ASSERT_TRUE(fields) << line;
    const int j = s.Find(name);
    ASSERT_GE(j, 0) << name;
    SCOPED_TRACE(name);
    EXPECT_LT(glm::length(dvec3(change.Position(Vec3(rest.world_position[j]))) - position), 1e-5);
    EXPECT_TRUE(RotationNear(turn * rest.world_rotation[j], rotation, 1e-5));
    ++bones;
  }
  EXPECT_EQ(bones, s.size());
}

TEST(FbxBlender, TheNodePoseWarningNamesTheJointsTheGltfPoses) {
  // The glTF's nodes are not in its bind pose (arms and legs posed); Blender's importer takes the bind
  // pose as the armature's rest and the node pose as its pose, and the FBX keeps both. The FBX reader takes
  // the bind pose and names the joints whose node transform differs: the glTF's own list.
  Assimp::Importer importer;
  const aiScene* gltf = importer.ReadFile(AvatarGltf(), 0);
  ASSERT_NE(gltf, nullptr) << importer.GetErrorString();
  const std::map<std::string, dmat4> bind = BindPose(*gltf);
  Result<CharacterFile> fbx = LoadCharacter(Avatar(), SkeletonOnly());
  ASSERT_TRUE(fbx) << fbx.message();
  std::vector<std::string> posed;
  for (const Joint& j : fbx->skeleton.joints()) {
    const aiNode* node = gltf->mRootNode->FindNode(j.name.c_str());
    ASSERT_NE(node, nullptr) << j.name;
    if (j.parent == kNoParent) continue;
    const dmat4 bind_local = glm::inverse(bind.at(fbx->skeleton[j.parent].name)) * bind.at(j.name);
    const dmat4 node_local = FromAi(node->mTransformation);
    if (AngleBetween(RotationOf(bind_local), RotationOf(node_local)) > 1e-4) posed.push_back(j.name);
  }
  ASSERT_FALSE(posed.empty());
  std::string list;
  for (const std::string& name : posed) list += (list.empty() ? "" : ", ") + name;
  EXPECT_TRUE(Mentions(AllWarnings(*fbx), "node pose differs from the bind pose at " + std::to_string(posed.size()) +
                                               " joints (" + list + ")"));
}

TEST(FbxBlender, FbxAndGltfLoadersAgreeOnTheRestPose) {
  Result<CharacterFile> gltf = LoadCharacter(AvatarGltf(), SkeletonOnly());
  if (!gltf && Mentions(gltf.message(), "not read yet")) GTEST_SKIP() << "the glTF reader is not there yet: " << gltf.message();
  ASSERT_TRUE(gltf) << gltf.message();
  Result<CharacterFile> fbx = LoadCharacter(Avatar(), SkeletonOnly());
  ASSERT_TRUE(fbx) << fbx.message();
  std::map<std::string, dmat4> gltf_world;
  const RestPose rest = ComputeRestPose(gltf->skeleton);
  for (size_t j = 0; j < gltf->skeleton.size(); ++j) {
    gltf_world[gltf->skeleton[j].name] = glm::translate(dmat4(1.0), rest.world_position[j]) * glm::mat4_cast(rest.world_rotation[j]);
  }
  EXPECT_EQ(gltf_world.size(), 17u);
  ExpectSameWorldRest(fbx->skeleton, gltf_world, gltf->skeleton.axes());
}

TEST(FbxBlender, ATakePlayedStartsAtItsFirstKeysAndAtTheGltfAnimationsFirstKeys) {
  LoadOptions options;
  options.clip = "Armature|walk_Armature";
  Result<CharacterFile> fbx = LoadCharacter(Avatar(), options);
  ASSERT_TRUE(fbx) << fbx.message();
  ExpectMotionShape(*fbx, 15, 25.0);
  ExpectTakeMatchesAssimpKeys(Avatar(), *fbx, 4);

  // Frame 0 against the FBX take's first keys, read here.
  Assimp::Importer fbx_importer;
  const aiScene* fbx_scene = fbx_importer.ReadFile(Avatar(), 0);
  ASSERT_NE(fbx_scene, nullptr);
  const aiAnimation& take = *fbx_scene->mAnimations[4];
  const Skeleton& s = fbx->skeleton;
  for (size_t j = 1; j < s.size(); ++j) {
    const aiNodeAnim* c = ChannelNamed(take, s[j].name);
    ASSERT_NE(c, nullptr) << s[j].name;
    ASSERT_EQ(c->mRotationKeys[0].mTime, 0.0);
    EXPECT_TRUE(RotationNear(ToGlmD(fbx->motion->Frame(0)[j]), FromAi(c->mRotationKeys[0].mValue), 1e-6)) << s[j].name;
  }

  // And against the glTF's "walk" (assimp's glTF importer): the same local rotations (the joint frames
  // are the glTF's), and the same root position in metres.
  Assimp::Importer gltf_importer;
  const aiScene* gltf = gltf_importer.ReadFile(AvatarGltf(), 0);
  ASSERT_NE(gltf, nullptr);
  const aiAnimation* walk = nullptr;
  for (unsigned a = 0; a < gltf->mNumAnimations; ++a) {
    if (std::string(gltf->mAnimations[a]->mName.C_Str()) == "walk") walk = gltf->mAnimations[a];
  }
  ASSERT_NE(walk, nullptr);
  for (size_t j = 0; j < s.size(); ++j) {
    const aiNodeAnim* c = ChannelNamed(*walk, s[j].name);
    ASSERT_NE(c, nullptr) << s[j].name;
    // The root's parent in the glTF (node "Armature") is the identity, so its local rotation is its world.
    EXPECT_TRUE(RotationNear(ToGlmD(fbx->motion->Frame(0)[j]), FromAi(c->mRotationKeys[0].mValue), 1e-5)) << s[j].name;
  }
  const aiNodeAnim* root = ChannelNamed(*walk, "Corpse");
  EXPECT_LT(glm::length(dvec3(fbx->motion->root_positions[0]) / 100.0 - FromAi(root->mPositionKeys[0].mValue)), 1e-5);
}

// --- Broken input --------------------------------------------------------------------------------------------

std::string TempPath(const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) / name).string();
}

Result<CharacterFile> LoadBytes(const std::string& bytes, const std::string& name) {
  const std::string path = TempPath(name);
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
  }
  return LoadCharacter(path);
}

TEST(FbxBroken, ATruncatedFileIsAnErrorNamingIt) {
  Result<std::string> bytes = ReadFile(Avatar());
  ASSERT_TRUE(bytes);
  for (size_t keep : {size_t{21}, size_t{27}, size_t{100}, bytes->size() / 3, bytes->size() / 2, bytes->size() - 200}) {
    SCOPED_TRACE(keep);
    Result<CharacterFile> file = LoadBytes(bytes->substr(0, keep), "cut.fbx");
    ASSERT_FALSE(file) << "a cut file loaded";
    EXPECT_TRUE(Mentions(file.message(), TempPath("cut.fbx") + ": ")) << file.message();
  }
  Result<std::string> ascii = ReadFile(Pivots());
  ASSERT_TRUE(ascii);
  Result<CharacterFile> cut = LoadBytes(ascii->substr(0, ascii->size() / 2), "cut_ascii.fbx");
  ASSERT_FALSE(cut);
  EXPECT_TRUE(Mentions(cut.message(), TempPath("cut_ascii.fbx") + ": "));
}

TEST(FbxBroken, RandomBytesNamedFbxAreAnError) {
  std::mt19937 random(7);
  for (int round = 0; round < 20; ++round) {
    std::string bytes(1 + random() % 4096, '\0');
    for (char& c : bytes) c = static_cast<char>(random());
    if (round % 2 == 1) bytes = std::string("Kaydara FBX Binary  \0", 21) + bytes;  // past the magic, garbage
    Result<CharacterFile> file = LoadBytes(bytes, "noise.fbx");
    ASSERT_FALSE(file) << "round " << round;
    EXPECT_TRUE(Mentions(file.message(), TempPath("noise.fbx") + ": "));
  }
  Result<CharacterFile> empty = LoadBytes("", "empty.fbx");
  ASSERT_FALSE(empty);
  EXPECT_TRUE(Mentions(empty.message(), TempPath("empty.fbx") + ": "));
}

// pivots.fbx with the first `from` replaced by `to`.
std::string PivotsWith(const std::string& from, const std::string& to) {
  Result<std::string> bytes = ReadFile(Pivots());
  EXPECT_TRUE(bytes);
  std::string text = bytes ? *bytes : std::string();
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(FbxBroken, AnAssertionInsideAssimpIsTheFilesErrorNotAnAbort) {
  // Hips' translation curve connected to a component that is not X, Y or Z: assimp 5.2 drops the curve,
  // then trips its own assertion (!inputs.empty()), which Debian's build (assertions on) turns into
  // std::abort() unless io/scene.cc's handler makes it an error.
  const std::string text = PivotsWith("C: \"OP\",505,504, \"d|X\"", "C: \"OP\",505,504, \"d|W\"");
  Result<CharacterFile> file = LoadBytes(text, "assert.fbx");
  ASSERT_FALSE(file);
  EXPECT_TRUE(Mentions(file.message(), TempPath("assert.fbx") + ": assimp cannot read it as FBX: assimp's check '!inputs.empty()' failed"));
}

TEST(FbxBroken, NotFiniteTransformsAndKeysAreErrorsNamingTheNode) {
  Result<std::string> bytes = ReadFile(Pivots());
  ASSERT_TRUE(bytes);
  const auto replaced = [&](const std::string& from, const std::string& to) {
    std::string text = *bytes;
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    return text;
  };
  // Spine's Lcl Translation overflows to infinity. (assimp drops a NaN transform component itself, as if
  // it were zero: NaN fails its "is this component there" test.)
  const std::string spine = "P: \"Lcl Translation\", \"Lcl Translation\", \"\", \"A\",0,0,10";
  Result<CharacterFile> file =
      LoadBytes(replaced(spine, "P: \"Lcl Translation\", \"Lcl Translation\", \"\", \"A\",0,0,1e999"), "inf_node.fbx");
  ASSERT_FALSE(file);
  EXPECT_TRUE(Mentions(file.message(), TempPath("inf_node.fbx") + ": node 'Spine': its Translation is not finite"));

  // A NaN in a bone's offset (inverse bind) matrix.
  Result<CharacterFile> offset = LoadBytes(replaced("a: 0.43301270189221935,0,0.24999999999999994", "a: nan,0,0.24999999999999994"),
                                           "nan_offset.fbx");
  ASSERT_FALSE(offset);
  EXPECT_TRUE(Mentions(offset.message(), TempPath("nan_offset.fbx") + ": bone 'Hips': its offset (inverse bind) matrix in mesh 'Body' is not finite"));

  // A NaN key in Hips' translation: the take is refused, naming it and the node; the skeleton alone still
  // loads. (A NaN or infinite Euler angle never gets here: assimp reads it as no turn.)
  Result<CharacterFile> moved = LoadBytes(replaced("a: 40,50", "a: 40,nan"), "nan_key.fbx");
  ASSERT_FALSE(moved);
  EXPECT_TRUE(Mentions(moved.message(), TempPath("nan_key.fbx") + ": take 'Wave': node 'Hips': a key is not finite"));
  Result<CharacterFile> skeleton = LoadCharacter(TempPath("nan_key.fbx"), SkeletonOnly());
  EXPECT_TRUE(skeleton) << skeleton.message();
}

// --- Limits: what a file may make assimp allocate, measured before assimp reads it (io/fbx_budget.h) ---------------

// The first array property of the record `name` in a binary FBX 7.4 (32-bit record headers): the offset
// of its type byte, found by the name's length byte and bytes; its element count follows the type.
size_t ArrayOf(const std::string& bytes, const std::string& name) {
  const size_t at = bytes.find(static_cast<char>(name.size()) + name);
  return at == std::string::npos ? at : at + 1 + name.size();
}

void SetCount(std::string& bytes, size_t array, uint32_t count) { std::memcpy(&bytes[array + 1], &count, 4); }

TEST(FbxLimits, ACompressedArrayDeclaringMillionsOfElementsIsRefusedBeforeAssimpAllocatesThem) {
  Result<std::string> bytes = ReadFile(Avatar());
  ASSERT_TRUE(bytes);
  const size_t vertices = ArrayOf(*bytes, "Vertices");
  ASSERT_NE(vertices, std::string::npos);
  ASSERT_EQ((*bytes)[vertices], 'd');
  ASSERT_EQ((*bytes)[vertices + 5], 1) << "the avatar's vertices are a compressed array";
  // 2^24 doubles (128 MiB) against a limit of 64 MiB.
  std::string raised = *bytes;
  SetCount(raised, vertices, 1u << 24);
  LoadOptions options;
  options.limits.bytes = 64 << 20;
  Result<CharacterFile> file = ParseCharacter(raised, "raised.fbx", options);
  ASSERT_FALSE(file);
  EXPECT_TRUE(Mentions(file.message(), "raised.fbx: reading it would take more than the load limit of 64.0 MiB: its "
                                       "arrays decode to at least 128."));
  EXPECT_TRUE(Mentions(file.message(), "(the largest, 'Vertices' at byte " + std::to_string(vertices - 21) +
                                           ", 128.0 MiB)"));
  EXPECT_TRUE(Mentions(file.message(), "ANIMERA_MAX_LOAD_MB raises the limit"));
  // 2^26 doubles are the default limit of 512 MiB by themselves, and the file has other arrays.
  SetCount(raised, vertices, 1u << 26);
  Result<CharacterFile> by_default = ParseCharacter(raised, "raised.fbx");
  ASSERT_FALSE(by_default);
  EXPECT_TRUE(Mentions(by_default.message(), "more than the load limit of 512.0 MiB"));
  // The file as it is fits a limit of 2 MiB: its arrays decode to about a megabyte.
  options.limits.bytes = 2 << 20;
  Result<CharacterFile> avatar = ParseCharacter(*bytes, "avatar.fbx", options);
  EXPECT_TRUE(avatar) << avatar.message();
}

TEST(FbxLimits, AnAsciiArrayIsCountedByItsDeclaredLength) {
  const std::string text = PivotsWith("KeyTime: *2 {", "KeyTime: *268435456 {");
  Result<CharacterFile> file = ParseCharacter(text, "long.fbx");
  ASSERT_FALSE(file);
  EXPECT_TRUE(Mentions(file.message(), "long.fbx: reading it would take more than the load limit of 512.0 MiB"));
  EXPECT_TRUE(Mentions(file.message(), "(the largest, 'KeyTime' at byte " + std::to_string(text.find("KeyTime: *268435456")) +
                                           ", 2048.0 MiB)"));
}

// A rotation curve that turns 1e23 degrees between two keys made assimp's converter add a key per 180
// degrees: 3 GB and more than a minute. Measured first, it is refused at once.
TEST(FbxLimits, ACurveTurningAHugeAngleIsRefusedByTheKeysItWouldMake) {
  const auto with_turn = [](const std::string& degrees) { return PivotsWith("a: 10,40\n", "a: 10," + degrees + "\n"); };
  Result<CharacterFile> huge = ParseCharacter(with_turn("1e23"), "turn.fbx");
  ASSERT_FALSE(huge);
  EXPECT_TRUE(Mentions(huge.message(), "turn.fbx: reading it would take more than the load limit of 512.0 MiB"));
  EXPECT_TRUE(Mentions(huge.message(), "keys (80 bytes each)"));
  // 1.8e7 degrees make 100 000 keys, 8 MB: refused under a limit of 4 MiB, read under the default.
  LoadOptions options;
  options.limits.bytes = 4 << 20;
  Result<CharacterFile> small_limit = ParseCharacter(with_turn("1.8e7"), "turn.fbx", options);
  ASSERT_FALSE(small_limit);
  EXPECT_TRUE(Mentions(small_limit.message(), "its takes make at least 100"));
  Result<CharacterFile> read = ParseCharacter(with_turn("1.8e7"), "turn.fbx");
  EXPECT_TRUE(read) << read.message();
}

TEST(FbxLimits, EveryFbxFileAssimpShipsMeasuresUnder64MiB) {
  for (const auto& entry : std::filesystem::recursive_directory_iterator(AssimpFbxDir())) {
    if (!entry.is_regular_file()) continue;
    Result<std::string> bytes = ReadFile(entry.path().string());
    ASSERT_TRUE(bytes);
    const fbx::FbxCost cost = fbx::MeasureFbx(*bytes, LoadLimits{}.bytes);
    EXPECT_LT(cost.bytes(), uint64_t{64} << 20) << entry.path();
  }
}

}  // namespace
}  // namespace animera
