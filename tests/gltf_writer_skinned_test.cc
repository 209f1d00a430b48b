// SPDX-License-Identifier: MIT
//
// glTF output written into a skinned character's own file (a HumanIK made here with what exporters leave in
// such files): it keeps its meshes, materials, skin, images, extensions and extras, plays the retarget on
// its nodes, refuses JSON nested too deep, and allocates nothing per key.
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <glm/gtc/type_ptr.hpp>

#include "base/text_reader.h"
#include "allocation_counter.h"
#include "gltf_writer_harness.h"

namespace animera {
namespace {

using namespace gltf_writer_harness;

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
