// SPDX-License-Identifier: MIT
//
// What the FBX tests (fbx*_test.cc) share: the files they read, what every skeleton read from FBX must be,
// and assimp read again (its matrices, its channels sampled between keys), so the expected values come from
// assimp or from a formula written out in the tests, never from io/scene.cc.
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <gtest/gtest.h>

#include "io/formats.h"
#include "io/scene.h"
#include "rig/skeleton.h"
#include "test_support.h"

namespace animera::fbx_harness {

using glm::dmat3;
using glm::dmat4;
using glm::dquat;
using glm::dvec3;
using test::RotationNear;
using test::TestData;

// --- Files ---------------------------------------------------------------------------------------------

inline std::filesystem::path AssimpFbxDir() { return std::filesystem::path(ANIMERA_CAPTURE_DIR).parent_path() / "FBX"; }

inline std::string AssimpFbx(const std::string& name) {
  const std::string path = (AssimpFbxDir() / name).string();
  if (!std::filesystem::exists(path)) ADD_FAILURE() << path << " is missing: install Debian's assimp-testmodels";
  return path;
}

inline std::string Avatar() { return TestData("characters/avatar.fbx"); }
inline std::string Pivots() { return TestData("characters/pivots.fbx"); }

inline ::testing::AssertionResult Mentions(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << part << "\"";
}

inline std::string AllWarnings(const CharacterFile& file) {
  std::string all;
  for (const std::string& w : file.warnings) all += w + "\n";
  return all;
}

// --- What every skeleton read from FBX must be ---------------------------------------------------------------

inline void ExpectWellFormed(const Skeleton& skeleton) {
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

inline void ExpectMotionShape(const CharacterFile& file, size_t frames, double fps) {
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

// --- assimp, read again --------------------------------------------------------------------------------------

inline dmat4 FromAi(const aiMatrix4x4& m) {
  dmat4 r(1.0);
  for (int row = 0; row < 4; ++row) {
    for (int col = 0; col < 4; ++col) r[col][row] = m[row][col];
  }
  return r;
}
inline dquat FromAi(const aiQuaternion& q) { return glm::normalize(dquat(q.w, q.x, q.y, q.z)); }
inline dvec3 FromAi(const aiVector3D& v) { return dvec3(v.x, v.y, v.z); }

// The rotation of a matrix with its (uniform) scale divided out.
inline dquat RotationOf(const dmat4& m) {
  dmat3 a(m);
  for (int c = 0; c < 3; ++c) a[c] = glm::normalize(a[c]);
  return glm::normalize(glm::quat_cast(a));
}

inline const aiNodeAnim* ChannelNamed(const aiAnimation& take, const std::string& name) {
  for (unsigned c = 0; c < take.mNumChannels; ++c) {
    if (name == take.mChannels[c]->mNodeName.C_Str()) return take.mChannels[c];
  }
  return nullptr;
}

// A channel's transform at `ticks`: lerp and slerp between its keys, held before the first and after the
// last.
template <class Key, class Value, class Mix>
inline Value SampleKeys(const Key* keys, unsigned count, double ticks, Mix mix) {
  if (count == 1 || ticks <= keys[0].mTime) return Value(FromAi(keys[0].mValue));
  for (unsigned k = 0; k + 1 < count; ++k) {
    if (ticks <= keys[k + 1].mTime) {
      const double f = (ticks - keys[k].mTime) / (keys[k + 1].mTime - keys[k].mTime);
      return mix(Value(FromAi(keys[k].mValue)), Value(FromAi(keys[k + 1].mValue)), f);
    }
  }
  return Value(FromAi(keys[count - 1].mValue));
}

inline dmat4 ChannelAt(const aiNodeAnim& c, double ticks) {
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
inline void ExpectTakeMatchesAssimpKeys(const std::string& path, const CharacterFile& file, unsigned take_index) {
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

}  // namespace animera::fbx_harness
