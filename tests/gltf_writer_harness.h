// SPDX-License-Identifier: MIT
//
// What the glTF writer's tests (gltf_writer*_test.cc) share: CMU retargeted onto a character, a swinging
// motion, and written files read back without our reader (TinyGLTF's model posed by hand, assimp's counts)
// to be checked against the skeleton's own pose.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include "io/formats.h"
#include "io/gltf_writer.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "rig/retarget_clip.h"
#include "test_support.h"

namespace animera::gltf_writer_harness {

inline std::string TempPath(const std::string& name) { return ::testing::TempDir() + "/animera_gltf_writer_" + name; }

struct Retargeted {
  Skeleton target;
  Motion motion;
};
// CMU 01_01 through the automatic map onto `target`, as `animera retarget` does.
inline Retargeted RetargetCmuOnto(const Skeleton& target) {
  Result<CharacterFile> source = LoadCharacter(test::Capture("01_01.bvh"));
  EXPECT_TRUE(source.ok()) << source.message();
  Result<Retarget> rig = BuildRetarget(source->skeleton, target, AutoJointMap(source->skeleton, target));
  EXPECT_TRUE(rig.ok()) << rig.message();
  return {target, RetargetClip(*rig, *source->motion)};
}

inline Skeleton Builtin(const std::string& name) {
  Result<CharacterFile> file = LoadCharacter(name, SkeletonOnly());
  EXPECT_TRUE(file.ok()) << file.message();
  return file->skeleton;
}

// Reading written files without our reader: assimp, and TinyGLTF's model evaluated by hand.

inline glm::dquat ToGlmD(const aiQuaternion& q) { return glm::dquat(q.w, q.x, q.y, q.z); }

inline tinygltf::Model LoadTiny(const std::string& path, std::string* warnings = nullptr) {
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
inline std::vector<double> Element(const tinygltf::Model& m, int accessor, size_t i) {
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

inline glm::dmat4 NodeMatrix(const std::vector<double>& t, const std::vector<double>& r, const std::vector<double>& s) {
  glm::dmat4 m(1.0);
  if (t.size() == 3) m = glm::translate(m, glm::dvec3(t[0], t[1], t[2]));
  if (r.size() == 4) m = m * glm::mat4_cast(glm::dquat(r[3], r[0], r[1], r[2]));
  if (s.size() == 3) m = glm::scale(m, glm::dvec3(s[0], s[1], s[2]));
  return m;
}

// Every node's world transform when animation `animation` (-1: none) is at its key `key`: the node's
// own translation, rotation and scale, with the animation's channels' values put in (a channel with
// fewer keys holds its last).
inline std::vector<glm::dmat4> PosedWorlds(const tinygltf::Model& m, int animation, size_t key) {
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

inline glm::dquat RotationOf(const glm::dmat4& m) {
  glm::dmat3 r(m);
  for (int c = 0; c < 3; ++c) r[c] = glm::normalize(r[c]);
  return glm::quat_cast(r);
}

inline int FindAnimation(const tinygltf::Model& m, const std::string& name) {
  for (size_t a = 0; a < m.animations.size(); ++a) {
    if (m.animations[a].name == name) return static_cast<int>(a);
  }
  return -1;
}

// The node of a name as the glTF reader gives it: the node's name, "node N" for an unnamed node N.
inline int FindNodeIndex(const tinygltf::Model& m, const std::string& name) {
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
inline Posed Pose(const Skeleton& skeleton, const Motion& motion, size_t frame) {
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

// A motion on any skeleton: each joint swinging about its own axis, root moving along X.
inline Motion Swing(const Skeleton& skeleton, size_t frames) {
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

struct SceneCounts {
  std::vector<unsigned> vertices, bones;
  std::vector<std::string> materials;
  unsigned animations = 0;
};
inline SceneCounts Count(const std::string& path) {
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
inline void ExpectNodesFollowTheSkeleton(const tinygltf::Model& m, int animation, const Skeleton& skeleton, const Motion& motion,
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

}  // namespace animera::gltf_writer_harness
