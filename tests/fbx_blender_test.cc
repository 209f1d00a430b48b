// SPDX-License-Identifier: MIT
//
// The FBX Blender writes from the Castle Game Engine avatar, against the glTF it came from (fbx_harness.h):
// its armature and takes, world rest transforms equal to the glTF's and to what Blender's FBX importer reads,
// the node-pose warning, and a take's first keys.
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "base/text_reader.h"
#include "math/axes.h"
#include "fbx_harness.h"

namespace animera {
namespace {

using namespace fbx_harness;

// glTF's axes: Y up, the front of the asset faces +Z, right-handed, metres.
constexpr AxisConvention kGltfAxes{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 1.0};

std::string AvatarGltf() {
  const std::string path = "/usr/share/doc/castle-game-engine-doc/examples/fps_game/data/avatar/avatar.gltf";
  if (!std::filesystem::exists(path)) ADD_FAILURE() << path << " is missing: install Debian's castle-game-engine-doc";
  return path;
}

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

}  // namespace
}  // namespace animera
