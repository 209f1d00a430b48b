// SPDX-License-Identifier: MIT
//
// glTF 2.0 and VRM characters through the registry: castle-game-engine's fps_game avatar (its nodes'
// pose is not its bind pose), assimp-testmodels' simple_skin and broken files, the two VRM test files
// made from the avatar by tools/make_test_vrm.py, and small files written here. Expected values come
// from a small glTF reader in this file (its own JSON parser, base64 and GLB chunks, matrices), which
// shares no code with src/io/gltf.cc or TinyGLTF.
#include "io/gltf.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "base/text_reader.h"
#include "io/formats.h"
#include "io/glb.h"
#include "io/json_depth.h"
#include "math/axes.h"
#include "oracle.h"
#include "rig/joint_map.h"
#include "rig/name_families.h"
#include "rig/retarget_builder.h"
#include "rig/retarget_clip.h"
#include "test_support.h"

namespace animera {
namespace {

constexpr const char* kAvatar = ANIMERA_AVATAR_GLTF;
constexpr const char* kAssimpGltf = "/usr/share/assimp/models/glTF2";

std::string Vrm(int version) {
  return std::string(ANIMERA_GENERATED_DIR) + (version == 0 ? "/avatar_vrm0.vrm" : "/avatar_vrm1.vrm");
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

bool Contains(const std::string& text, std::string_view part) { return text.find(part) != std::string::npos; }

std::string AllWarnings(const CharacterFile& file) {
  std::string all;
  for (const std::string& w : file.warnings) all += w + "\n";
  return all;
}

// ---------------------------------------------------------------------------------------------------
// An independent glTF reader, just enough for the expected values.

struct Json {
  enum class Kind { kNull, kBool, kNumber, kString, kArray, kObject };
  Kind kind = Kind::kNull;
  double number = 0;
  bool boolean = false;
  std::string text;
  std::vector<Json> items;
  std::vector<std::pair<std::string, Json>> members;

  const Json& operator[](std::string_view key) const {
    static const Json null;
    for (const auto& [k, v] : members) {
      if (k == key) return v;
    }
    return null;
  }
  const Json& operator[](size_t i) const {
    static const Json null;
    return i < items.size() ? items[i] : null;
  }
  bool Has(std::string_view key) const {
    return std::any_of(members.begin(), members.end(), [&](const auto& m) { return m.first == key; });
  }
  size_t size() const { return items.size(); }
  int Int() const { return static_cast<int>(number); }
};

class JsonParser {
 public:
  explicit JsonParser(std::string_view text) : s_(text) {}
  Json Parse() {
    Json v = Value();
    Space();
    if (i_ != s_.size()) Throw("text after the value");
    return v;
  }

 private:
  [[noreturn]] void Throw(const char* what) const {
    throw std::runtime_error("JSON: " + std::string(what) + " at " + std::to_string(i_));
  }
  void Space() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r')) ++i_;
  }
  char Peek() {
    Space();
    if (i_ >= s_.size()) Throw("unexpected end");
    return s_[i_];
  }
  void Expect(char c) {
    if (Peek() != c) Throw("unexpected character");
    ++i_;
  }
  std::string String() {
    Expect('"');
    std::string out;
    while (i_ < s_.size() && s_[i_] != '"') {
      char c = s_[i_++];
      if (c == '\\') {
        if (i_ >= s_.size()) Throw("bad escape");
        const char e = s_[i_++];
        switch (e) {
          case 'n':
            c = '\n';
            break;
          case 't':
            c = '\t';
            break;
          case 'r':
            c = '\r';
            break;
          case 'b':
            c = '\b';
            break;
          case 'f':
            c = '\f';
            break;
          case 'u': {
            if (i_ + 4 > s_.size()) Throw("bad \\u");
            const unsigned code = static_cast<unsigned>(std::stoul(std::string(s_.substr(i_, 4)), nullptr, 16));
            i_ += 4;
            if (code < 0x80) {
              out += static_cast<char>(code);
            } else if (code < 0x800) {
              out += static_cast<char>(0xC0 | (code >> 6));
              out += static_cast<char>(0x80 | (code & 0x3F));
            } else {
              out += static_cast<char>(0xE0 | (code >> 12));
              out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
              out += static_cast<char>(0x80 | (code & 0x3F));
            }
            continue;
          }
          default:
            c = e;  // \" \\ \/
        }
      }
      out += c;
    }
    Expect('"');
    return out;
  }
  Json Value() {
    Json v;
    const char c = Peek();
    if (c == '{') {
      v.kind = Json::Kind::kObject;
      ++i_;
      if (Peek() == '}') {
        ++i_;
        return v;
      }
      while (true) {
        std::string key = String();
        Expect(':');
        v.members.emplace_back(std::move(key), Value());
        if (Peek() == ',') {
          ++i_;
          continue;
        }
        Expect('}');
        return v;
      }
    }
    if (c == '[') {
      v.kind = Json::Kind::kArray;
      ++i_;
      if (Peek() == ']') {
        ++i_;
        return v;
      }
      while (true) {
        v.items.push_back(Value());
        if (Peek() == ',') {
          ++i_;
          continue;
        }
        Expect(']');
        return v;
      }
    }
    if (c == '"') {
      v.kind = Json::Kind::kString;
      v.text = String();
      return v;
    }
    for (const char* literal : {"true", "false", "null"}) {
      if (s_.substr(i_, std::strlen(literal)) == literal) {
        i_ += std::strlen(literal);
        v.kind = literal[0] == 'n' ? Json::Kind::kNull : Json::Kind::kBool;
        v.boolean = literal[0] == 't';
        return v;
      }
    }
    size_t used = 0;
    v.kind = Json::Kind::kNumber;
    v.number = std::stod(std::string(s_.substr(i_, 64)), &used);
    i_ += used;
    return v;
  }

  std::string_view s_;
  size_t i_ = 0;
};

std::string Base64Decode(std::string_view text) {
  std::string out;
  unsigned bits = 0;
  int count = 0;
  for (const char c : text) {
    int v;
    if (c >= 'A' && c <= 'Z')
      v = c - 'A';
    else if (c >= 'a' && c <= 'z')
      v = c - 'a' + 26;
    else if (c >= '0' && c <= '9')
      v = c - '0' + 52;
    else if (c == '+')
      v = 62;
    else if (c == '/')
      v = 63;
    else
      continue;  // '=' and line breaks
    bits = (bits << 6) | static_cast<unsigned>(v);
    count += 6;
    if (count >= 8) {
      count -= 8;
      out += static_cast<char>((bits >> count) & 0xFF);
    }
  }
  return out;
}

std::string Base64Encode(std::string_view bytes) {
  static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    for (int k = 18; k >= 0; k -= 6) out += digits[(v >> k) & 63];
  }
  if (i < bytes.size()) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += digits[(v >> 18) & 63];
    out += digits[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? digits[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

struct TestModel {
  Json json;
  std::vector<std::string> buffers;

  static TestModel Load(const std::string& path) {
    TestModel m;
    const std::string bytes = ReadBytes(path);
    std::string bin;
    if (bytes.substr(0, 4) == "glTF") {
      uint32_t json_length;
      std::memcpy(&json_length, bytes.data() + 12, 4);
      m.json = JsonParser(std::string_view(bytes).substr(20, json_length)).Parse();
      const size_t bin_at = 20 + json_length;
      if (bin_at + 8 <= bytes.size()) {
        uint32_t bin_length;
        std::memcpy(&bin_length, bytes.data() + bin_at, 4);
        bin = bytes.substr(bin_at + 8, bin_length);
      }
    } else {
      m.json = JsonParser(bytes).Parse();
    }
    for (size_t b = 0; b < m.json["buffers"].size(); ++b) {
      const Json& buffer = m.json["buffers"][b];
      if (!buffer.Has("uri")) {
        m.buffers.push_back(bin);
      } else if (buffer["uri"].text.rfind("data:", 0) == 0) {
        m.buffers.push_back(Base64Decode(buffer["uri"].text.substr(buffer["uri"].text.find(',') + 1)));
      } else {
        m.buffers.push_back(ReadBytes((std::filesystem::path(path).parent_path() / buffer["uri"].text).string()));
      }
    }
    return m;
  }

  // A float accessor's components, element after element.
  std::vector<double> Floats(int index) const {
    const Json& a = json["accessors"][static_cast<size_t>(index)];
    EXPECT_EQ(a["componentType"].Int(), 5126);
    const std::map<std::string, int> widths = {{"SCALAR", 1}, {"VEC3", 3}, {"VEC4", 4}, {"MAT4", 16}};
    const int width = widths.at(a["type"].text);
    const Json& view = json["bufferViews"][static_cast<size_t>(a["bufferView"].Int())];
    const std::string& data = buffers[static_cast<size_t>(view["buffer"].Int())];
    const size_t stride =
        view.Has("byteStride") ? static_cast<size_t>(view["byteStride"].Int()) : 4u * static_cast<size_t>(width);
    const size_t start = static_cast<size_t>(view["byteOffset"].number + a["byteOffset"].number);
    std::vector<double> out;
    for (size_t i = 0; i < static_cast<size_t>(a["count"].Int()); ++i) {
      for (int k = 0; k < width; ++k) {
        float f;
        std::memcpy(&f, data.data() + start + i * stride + 4 * static_cast<size_t>(k), 4);
        out.push_back(f);
      }
    }
    return out;
  }

  const Json& Node(int i) const { return json["nodes"][static_cast<size_t>(i)]; }
  int NodeCount() const { return static_cast<int>(json["nodes"].size()); }
  int FindNode(std::string_view name) const {
    for (int i = 0; i < NodeCount(); ++i) {
      if (Node(i)["name"].text == name) return i;
    }
    return -1;
  }
  int Parent(int node) const {
    for (int i = 0; i < NodeCount(); ++i) {
      for (const Json& c : Node(i)["children"].items) {
        if (c.Int() == node) return i;
      }
    }
    return -1;
  }
  // The node's local transform, with the translation and rotation given where they are animated.
  glm::dmat4 Local(int node, const glm::dvec3* t = nullptr, const glm::dquat* r = nullptr) const {
    const Json& n = Node(node);
    if (n.Has("matrix")) {
      glm::dmat4 m;
      for (int k = 0; k < 16; ++k) m[k / 4][k % 4] = n["matrix"][static_cast<size_t>(k)].number;
      return m;
    }
    glm::dvec3 translation(0.0), scale(1.0);
    glm::dquat rotation(1.0, 0.0, 0.0, 0.0);
    if (n.Has("translation"))
      translation = {n["translation"][0].number, n["translation"][1].number, n["translation"][2].number};
    if (n.Has("scale")) scale = {n["scale"][0].number, n["scale"][1].number, n["scale"][2].number};
    if (n.Has("rotation")) {
      rotation = glm::dquat(n["rotation"][3].number, n["rotation"][0].number, n["rotation"][1].number,
                            n["rotation"][2].number);
    }
    if (t != nullptr) translation = *t;
    if (r != nullptr) rotation = *r;
    glm::dmat4 m = glm::mat4_cast(glm::normalize(rotation));
    for (int col = 0; col < 3; ++col) m[col] *= scale[col];
    m[3] = glm::dvec4(translation, 1.0);
    return m;
  }
  glm::dmat4 World(int node) const {
    glm::dmat4 m = Local(node);
    for (int p = Parent(node); p != -1; p = Parent(p)) m = Local(p) * m;
    return m;
  }
  // Inverse bind matrix k of skin s.
  glm::dmat4 InverseBind(int skin, int k) const {
    const std::vector<double> all = Floats(json["skins"][static_cast<size_t>(skin)]["inverseBindMatrices"].Int());
    glm::dmat4 m;
    for (int e = 0; e < 16; ++e) m[e / 4][e % 4] = all[static_cast<size_t>(k) * 16 + static_cast<size_t>(e)];
    return m;
  }
};

glm::dquat RotationOf(const glm::dmat4& m) {
  const glm::dmat3 r(glm::normalize(glm::dvec3(m[0])), glm::normalize(glm::dvec3(m[1])),
                     glm::normalize(glm::dvec3(m[2])));
  return glm::normalize(glm::quat_cast(r));
}

double AngleDeg(glm::dvec3 a, glm::dvec3 b) {
  return std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0, 1.0)) * 57.29577951308232;
}

// ---------------------------------------------------------------------------------------------------
// Writing small glTF files.

class GltfWriter {
 public:
  // An accessor over new data; returns its index.
  int Add(const std::vector<float>& values, const std::string& type, int component_type = 5126) {
    while (bin_.size() % 4) bin_ += '\0';
    const size_t offset = bin_.size();
    if (component_type == 5126) {
      bin_.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float));
    } else {  // unsigned short
      for (const float v : values) {
        const auto u = static_cast<uint16_t>(v);
        bin_.append(reinterpret_cast<const char*>(&u), 2);
      }
    }
    const std::map<std::string, size_t> widths = {{"SCALAR", 1}, {"VEC3", 3}, {"VEC4", 4}, {"MAT4", 16}};
    views_.push_back("{\"buffer\":0,\"byteOffset\":" + std::to_string(offset) +
                     ",\"byteLength\":" + std::to_string(bin_.size() - offset) + "}");
    accessors_.push_back("{\"bufferView\":" + std::to_string(views_.size() - 1) +
                         ",\"componentType\":" + std::to_string(component_type) + ",\"count\":" +
                         std::to_string(values.size() / widths.at(type)) + ",\"type\":\"" + type + "\"}");
    return static_cast<int>(accessors_.size() - 1);
  }
  // Replaces an accessor's JSON (to break it).
  void SetAccessor(int index, std::string json) { accessors_[static_cast<size_t>(index)] = std::move(json); }
  void SetView(int index, std::string json) { views_[static_cast<size_t>(index)] = std::move(json); }

  std::string Json(const std::string& nodes, const std::string& skins, const std::string& animations = "",
                   const std::string& extra = "") const {
    std::string out = "{\"asset\":{\"version\":\"2.0\"},\"nodes\":[" + nodes + "]";
    if (!skins.empty()) out += ",\"skins\":[" + skins + "]";
    if (!animations.empty()) out += ",\"animations\":[" + animations + "]";
    if (!bin_.empty()) {
      out += ",\"accessors\":[" + Join(accessors_) + "],\"bufferViews\":[" + Join(views_) + "]";
      out += ",\"buffers\":[{\"byteLength\":" + std::to_string(bin_.size()) +
             ",\"uri\":\"data:application/octet-stream;base64," + Base64Encode(bin_) + "\"}]";
    }
    out += extra + "}";
    return out;
  }

 private:
  static std::string Join(const std::vector<std::string>& parts) {
    std::string out;
    for (const std::string& p : parts) out += (out.empty() ? "" : ",") + p;
    return out;
  }
  std::string bin_;
  std::vector<std::string> views_, accessors_;
};

// Inverse bind matrices (column-major floats) of the given world transforms.
std::vector<float> InverseBinds(const std::vector<glm::dmat4>& worlds) {
  std::vector<float> out;
  for (const glm::dmat4& w : worlds) {
    const glm::dmat4 inverse = glm::inverse(w);
    for (int e = 0; e < 16; ++e) out.push_back(static_cast<float>(inverse[e / 4][e % 4]));
  }
  return out;
}

glm::dmat4 Translation(double x, double y, double z) {
  glm::dmat4 m(1.0);
  m[3] = glm::dvec4(x, y, z, 1.0);
  return m;
}

glm::dquat AxisAngle(double degrees, glm::dvec3 axis) {
  return glm::angleAxis(degrees / 57.29577951308232, glm::normalize(axis));
}

Result<CharacterFile> Parse(const std::string& json, const LoadOptions& options = {}) {
  return ParseCharacter(json, "synthetic.gltf", options);
}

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

// ---------------------------------------------------------------------------------------------------
// VRM: the two files tools/make_test_vrm.py made from the avatar.

// The humanoid map of a VRM file, read here: bone name -> node.
std::map<std::string, int> HumanBones(const TestModel& model, int version) {
  std::map<std::string, int> bones;
  if (version == 0) {
    for (const Json& b : model.json["extensions"]["VRM"]["humanoid"]["humanBones"].items)
      bones[b["bone"].text] = b["node"].Int();
  } else {
    for (const auto& [bone, entry] : model.json["extensions"]["VRMC_vrm"]["humanoid"]["humanBones"].members)
      bones[bone] = entry["node"].Int();
  }
  return bones;
}

TEST(Vrm, RolesComeFromTheHumanoidMap) {
  for (const int version : {0, 1}) {
    const Result<CharacterFile> file = LoadCharacter(Vrm(version));
    ASSERT_TRUE(file.ok()) << file.message();
    const Skeleton& s = file->skeleton;
    EXPECT_EQ(file->format, "gltf");
    ASSERT_EQ(s.size(), 17u);
    ASSERT_EQ(s.roles().size(), s.size());
    const TestModel model = TestModel::Load(Vrm(version));
    const std::map<std::string, int> bones = HumanBones(model, version);
    EXPECT_EQ(bones.size(), 15u);
    const NameFamily& family = *FindFamily(version == 0 ? "unity" : "vrm1");
    size_t with_role = 0;
    for (size_t j = 0; j < s.size(); ++j) {
      const int node = model.FindNode(s[j].name);
      const auto it = std::find_if(bones.begin(), bones.end(), [&](const auto& b) { return b.second == node; });
      if (it == bones.end()) {
        EXPECT_EQ(s.roles()[j], Role::kCount) << s[j].name;
        continue;
      }
      EXPECT_EQ(s.roles()[j], RoleOfName(family, it->first)) << s[j].name;
      ++with_role;
    }
    EXPECT_EQ(with_role, 15u);
    // By hand, from the avatar's bone names.
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Corpse"))], Role::kHips);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("CorpseToNeck"))], Role::kSpine);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Neck"))], Role::kHead);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Arm1.L"))], Role::kLeftUpperArm);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Arm2.R"))], Role::kRightLowerArm);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Leg2.L"))], Role::kLeftLowerLeg);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Foot.R"))], Role::kRightFoot);
    EXPECT_EQ(s.roles()[static_cast<size_t>(s.Find("Corpse_L"))], Role::kCount);
    EXPECT_EQ(s.name(), version == 0 ? "castle-game-engine avatar (VRM 0.x test file)"
                                     : "castle-game-engine avatar (VRM 1.0 test file)");
    EXPECT_EQ(file->clips, (std::vector<std::string>{"bored", "crouch", "idle", "run", "walk"}));
  }
}

// VRM 0.x faces -Z: the file turns the avatar 180 degrees, so its left arm is on -X, and the axes say
// so; VRM 1.0 faces +Z like glTF.
TEST(Vrm, ZeroXFacesMinusZAndOneZeroPlusZ) {
  for (const int version : {0, 1}) {
    const Result<CharacterFile> file = LoadCharacter(Vrm(version), SkeletonOnly());
    ASSERT_TRUE(file.ok()) << file.message();
    const Skeleton& s = file->skeleton;
    EXPECT_EQ(s.axes(),
              (AxisConvention{Axis::kPosY, version == 0 ? Axis::kNegZ : Axis::kPosZ, Handedness::kRight, 1.0}));
    const RestPose rest = ComputeRestPose(s);
    const double left_x = rest.world_position[static_cast<size_t>(s.Find("Arm2.L"))].x;
    EXPECT_NEAR(left_x, version == 0 ? -0.4942 : 0.4942, 1e-3);
    // The same character either way: the rest positions differ by the turn about Y.
    const Result<CharacterFile> avatar = LoadCharacter(kAvatar, SkeletonOnly());
    ASSERT_TRUE(avatar.ok());
    const RestPose original = ComputeRestPose(avatar->skeleton);
    for (size_t j = 0; j < s.size(); ++j) {
      const glm::dvec3 p = original.world_position[static_cast<size_t>(avatar->skeleton.Find(s[j].name))];
      const glm::dvec3 expected = version == 0 ? glm::dvec3(-p.x, p.y, -p.z) : p;
      EXPECT_LT(glm::length(rest.world_position[j] - expected), 1e-5) << s[j].name;
    }
  }
}

TEST(Vrm, AutoJointMapUsesTheFilesRoles) {
  const Result<CharacterFile> cmu = LoadCharacter(test::Capture("01_01.bvh"), SkeletonOnly());
  ASSERT_TRUE(cmu.ok()) << cmu.message();
  for (const int version : {0, 1}) {
    const Result<CharacterFile> vrm = LoadCharacter(Vrm(version), SkeletonOnly());
    ASSERT_TRUE(vrm.ok()) << vrm.message();
    const JointMap map = AutoJointMap(cmu->skeleton, vrm->skeleton);
    EXPECT_TRUE(Contains(map.description, "roles from the file")) << map.description;
    const auto source_of = [&](const char* target) {
      const int s = map.source_of_target[static_cast<size_t>(vrm->skeleton.Find(target))];
      return s < 0 ? std::string("-") : cmu->skeleton[static_cast<size_t>(s)].name;
    };
    EXPECT_EQ(source_of("Corpse"), "Hips");
    EXPECT_EQ(source_of("CorpseToNeck"), "Spine");
    EXPECT_EQ(source_of("Neck"), "Head");
    EXPECT_EQ(source_of("CorpseToArm.L"), "LeftShoulder");
    EXPECT_EQ(source_of("Arm1.L"), "LeftArm");
    EXPECT_EQ(source_of("Arm2.L"), "LeftForeArm");
    EXPECT_EQ(source_of("Leg1.R"), "RightUpLeg");
    EXPECT_EQ(source_of("Leg2.R"), "RightLeg");
    EXPECT_EQ(source_of("Foot.R"), "RightFoot");
    EXPECT_EQ(source_of("Corpse_L"), "-");  // no role, and no CMU joint of that name
  }
}

// Small VRM files: a humanoid bone on a node outside the skin is warned about, bones without a Role
// (eyes, jaw) take none, VRM 1.0's thumb names are its own, and of several skins the one holding the
// hips is the body.
// A VRM animation (.vrma, VRMC_vrm_animation) and a VRM 1.0 file without a skinned mesh have a humanoid map
// and no skin: the humanoid bones are the joints, in the nodes' pose, and the clip plays on them.
std::string SkinlessHumanoid(const std::string& extension, const std::string& meta) {
  GltfWriter w;
  const int times = w.Add({0, 1}, "SCALAR");
  const float h = static_cast<float>(std::sqrt(0.5));
  const int turn = w.Add({0, 0, 0, 1, h, 0, 0, h}, "VEC4");  // none, then 90 degrees about X
  const int lift = w.Add({0, 1, 0, 0, 1.1f, 0}, "VEC3");
  const std::string nodes = R"({"name":"Hips","translation":[0,1,0],"children":[1]},)"
                            R"({"name":"Spine","translation":[0,0.2,0],"children":[2]},)"
                            R"({"name":"Neck","translation":[0,0.3,0],"children":[3]},)"
                            R"({"name":"Head","translation":[0,0.1,0]})";
  const std::string animation =
      R"({"name":"nod","channels":[{"sampler":0,"target":{"node":1,"path":"rotation"}},)"
      R"({"sampler":1,"target":{"node":0,"path":"translation"}}],"samplers":[{"input":)" + std::to_string(times) +
      R"(,"output":)" + std::to_string(turn) + R"(},{"input":)" + std::to_string(times) + R"(,"output":)" +
      std::to_string(lift) + "}]}";
  const std::string humanoid =
      R"("humanoid":{"humanBones":{"hips":{"node":0},"spine":{"node":1},"head":{"node":3}}})";
  return WriteGlb(w.Json(nodes, "", animation,
                         R"(,"extensionsUsed":[")" + extension + R"("],"extensions":{")" + extension +
                             R"(":{"specVersion":"1.0",)" + meta + humanoid + "}}"),
                  std::nullopt);
}

TEST(Vrm, AVrmAnimationWithoutASkinIsItsHumanoidAndPlays) {
  const Result<CharacterFile> file = ParseCharacter(SkinlessHumanoid("VRMC_vrm_animation", ""), "nod.vrma");
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->format, "gltf");
  const Skeleton& skeleton = file->skeleton;
  ASSERT_EQ(skeleton.size(), 3u);  // Neck, no humanoid bone, folds into Head
  EXPECT_EQ(skeleton[0].name, "Hips");
  EXPECT_EQ(skeleton[1].name, "Spine");
  EXPECT_EQ(skeleton[2].name, "Head");
  EXPECT_NEAR(skeleton[2].offset.y, 0.4, 1e-6);
  const NameFamily& vrm1 = *FindFamily("vrm1");
  ASSERT_EQ(skeleton.roles().size(), 3u);
  EXPECT_EQ(skeleton.roles()[0], RoleOfName(vrm1, "hips"));
  EXPECT_EQ(skeleton.roles()[1], RoleOfName(vrm1, "spine"));
  EXPECT_EQ(skeleton.roles()[2], RoleOfName(vrm1, "head"));
  EXPECT_EQ(skeleton.name(), "nod");  // no title: the file's stem
  EXPECT_TRUE(Contains(AllWarnings(*file), "nod.vrma: has no skin; the joints are its VRM humanoid's 3 bones"));
  ASSERT_TRUE(file->motion);
  const Motion& motion = *file->motion;
  ASSERT_EQ(motion.frame_count(), 31u);  // keys a second apart: sampled at 30 Hz
  const double half = std::sqrt(0.5);
  EXPECT_TRUE(test::RotationNear(motion.Frame(30)[1], Quat{static_cast<float>(half), 0, 0, static_cast<float>(half)}, 1e-6));
  const double quarter = std::sin(3.14159265358979323846 / 8);
  EXPECT_TRUE(test::RotationNear(motion.Frame(15)[1],
                                 Quat{static_cast<float>(quarter), 0, 0, static_cast<float>(std::cos(3.14159265358979323846 / 8))}, 1e-6));
  EXPECT_NEAR(motion.root_positions[30].y, 1.1, 1e-6);
  EXPECT_TRUE(test::RotationNear(motion.Frame(30)[0], Quat{}, 1e-9));
}

TEST(Vrm, AVrmOneFileWithoutASkinIsItsHumanoid) {
  const Result<CharacterFile> file =
      ParseCharacter(SkinlessHumanoid("VRMC_vrm", R"("meta":{"name":"Tiny"},)"), "tiny.vrm", SkeletonOnly());
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->skeleton.size(), 3u);
  EXPECT_EQ(file->skeleton.name(), "Tiny");
  EXPECT_EQ(file->skeleton.roles()[0], RoleOfName(*FindFamily("vrm1"), "hips"));
  // A plain glTF without a skin is still no character.
  const Result<CharacterFile> plain = Parse(GltfWriter().Json(R"({"name":"a"})", ""));
  ASSERT_FALSE(plain.ok());
  EXPECT_TRUE(Contains(plain.message(), "has no skin"));
}

TEST(Vrm, HumanoidMapEdgeCases) {
  const std::string nodes =
      R"({"name":"pelvis","children":[1,4]},{"name":"thumb1","children":[2]},{"name":"thumb2","children":[3]},)"
      R"({"name":"eye"},{"name":"jaw"},{"name":"hair"})";
  const std::string skins = R"({"name":"hair","joints":[5]},{"name":"body","joints":[0,1,2,4]})";
  {
    const std::string vrm0 =
        R"(,"extensions":{"VRM":{"meta":{"title":"zero"},"humanoid":{"humanBones":[)"
        R"({"bone":"hips","node":0},{"bone":"leftThumbProximal","node":1},{"bone":"leftThumbIntermediate","node":2},)"
        R"({"bone":"leftEye","node":3},{"bone":"jaw","node":4},{"bone":"hips","node":4},{"bone":"spine","node":99},)"
        R"({"node":1}]}}})";
    const Result<CharacterFile> file = Parse(GltfWriter().Json(nodes, skins, "", vrm0));
    ASSERT_TRUE(file.ok()) << file.message();
    const Skeleton& s = file->skeleton;
    ASSERT_EQ(s.size(), 4u);  // the body skin: pelvis, thumb1, thumb2, jaw
    EXPECT_EQ(s.name(), "zero");
    EXPECT_EQ(s.axes().forward, Axis::kNegZ);
    EXPECT_EQ(s.roles(), (std::vector<Role>{Role::kHips, Role::kLeftThumb1, Role::kLeftThumb2, Role::kCount}));
    const std::string warnings = AllWarnings(*file);
    EXPECT_TRUE(Contains(
        warnings, "VRM humanoid bones that are not joints of skin 'body' have no role: 'leftEye' (node 3 'eye')"))
        << warnings;
    EXPECT_TRUE(Contains(warnings, "VRM humanoid bone 'hips' (node 4 'jaw') repeats a bone or a node")) << warnings;
    EXPECT_TRUE(Contains(warnings, "humanBones[6] 'spine': node 99 is not a node of this file")) << warnings;
    EXPECT_TRUE(Contains(warnings, "humanBones[7]: has no bone name")) << warnings;
  }
  {
    const std::string vrm1 =
        R"(,"extensions":{"VRMC_vrm":{"specVersion":"1.0","humanoid":{"humanBones":{)"
        R"("hips":{"node":0},"leftThumbMetacarpal":{"node":1},"leftThumbProximal":{"node":2},"jaw":{"node":4}}}}})";
    const Result<CharacterFile> file = Parse(GltfWriter().Json(nodes, skins, "", vrm1));
    ASSERT_TRUE(file.ok()) << file.message();
    const Skeleton& s = file->skeleton;
    EXPECT_EQ(s.axes().forward, Axis::kPosZ);
    EXPECT_EQ(s.roles(), (std::vector<Role>{Role::kHips, Role::kLeftThumb1, Role::kLeftThumb2, Role::kCount}));
    EXPECT_EQ(s.name(), "body");  // no meta name: the skin's
  }
  {
    const std::string broken = R"(,"extensions":{"VRM":{"humanoid":{"humanBones":{"hips":0}}}})";
    const Result<CharacterFile> file = Parse(GltfWriter().Json(nodes, R"({"joints":[0,1]})", "", broken));
    ASSERT_TRUE(file.ok()) << file.message();
    EXPECT_EQ(file->skeleton.roles(), (std::vector<Role>{Role::kCount, Role::kCount}));
    EXPECT_TRUE(Contains(AllWarnings(*file), "VRM.humanoid.humanBones is not an array; no humanoid roles"))
        << AllWarnings(*file);
  }
}

// ---------------------------------------------------------------------------------------------------
// CMU capture onto the avatar: the plain glTF (mapped as the VRM 1.0 file's roles map it, by name),
// and the VRM 0.x file, which faces the other way.

struct Target {
  std::string label;
  CharacterFile file;
  JointMap map;
};

std::vector<Target> Targets(const Skeleton& cmu) {
  std::vector<Target> targets;
  const Result<CharacterFile> vrm1 = LoadCharacter(Vrm(1), SkeletonOnly());
  const Result<CharacterFile> vrm0 = LoadCharacter(Vrm(0), SkeletonOnly());
  const Result<CharacterFile> avatar = LoadCharacter(kAvatar, SkeletonOnly());
  EXPECT_TRUE(vrm1.ok() && vrm0.ok() && avatar.ok());
  if (!vrm1.ok() || !vrm0.ok() || !avatar.ok()) return targets;
  const JointMap roles = AutoJointMap(cmu, vrm1->skeleton);
  std::string text;
  for (size_t t = 0; t < roles.source_of_target.size(); ++t) {
    if (roles.source_of_target[t] >= 0)
      text += vrm1->skeleton[t].name + " = " + cmu[static_cast<size_t>(roles.source_of_target[t])].name + "\n";
  }
  Result<JointMap> by_name = ParseJointMap(text, "map from the VRM 1.0 roles", cmu, avatar->skeleton);
  EXPECT_TRUE(by_name.ok()) << by_name.message();
  targets.push_back({"avatar.gltf", *avatar, *by_name});
  targets.push_back({"avatar_vrm0.vrm", *vrm0, AutoJointMap(cmu, vrm0->skeleton)});
  return targets;
}

// Without alignment each mapped target joint turns from its rest pose exactly as its source joint
// does, seen in the target's axes: H_j H0_j^-1 = C (G_i G0_i^-1) C^-1, C the axis conversion (a
// half turn about Y for VRM 0.x). And the whole frame equals the test oracle's retarget.
TEST(GltfRetarget, CmuToAvatarWithoutAlignmentWorldRotationsFollowTheSource) {
  const Result<CharacterFile> cmu = LoadCharacter(test::Capture("01_01.bvh"));
  ASSERT_TRUE(cmu.ok()) << cmu.message();
  const Skeleton& source = cmu->skeleton;
  const std::vector<glm::dmat3> g0 = test::WorldRotations(source, test::ToDouble(std::vector<Quat>(source.size())));
  for (const Target& target : Targets(source)) {
    const Skeleton& ts = target.file.skeleton;
    RetargetOptions options;
    options.align_rest_pose = false;
    const Result<Retarget> rig = BuildRetarget(source, ts, target.map, options);
    ASSERT_TRUE(rig.ok()) << rig.message();
    EXPECT_EQ(rig->coverage.mapped.size(), 15u) << target.label;
    const Motion out = RetargetClip(*rig, *cmu->motion);
    const glm::dmat3 c =
        ConversionMatrix(source.axes(), ts.axes()) / (ts.axes().units_per_meter / source.axes().units_per_meter);
    std::vector<glm::dquat> rest_local;
    for (const Joint& j : ts.joints()) rest_local.push_back(ToGlmD(j.rest_rotation));
    const std::vector<glm::dmat3> h0 = test::WorldRotations(ts, rest_local);
    test::OracleRig oracle{
        &source, &ts, target.map.source_of_target, rest_local, ConversionMatrix(source.axes(), ts.axes()), 1.0};
    double worst = 0, worst_oracle = 0;
    size_t compared = 0;
    for (size_t f = 0; f < out.frame_count(); f += 5) {
      const std::vector<glm::dmat3> g = test::WorldRotations(source, test::ToDouble(cmu->motion->Frame(f)));
      const std::vector<glm::dmat3> h = test::WorldRotations(ts, test::ToDouble(out.Frame(f)));
      for (size_t j = 0; j < ts.size(); ++j) {
        const int i = target.map.source_of_target[j];
        if (i < 0) continue;
        const glm::dmat3 expected =
            c * (g[static_cast<size_t>(i)] * glm::transpose(g0[static_cast<size_t>(i)])) * glm::transpose(c);
        worst = std::max(worst, AngleBetween(glm::quat_cast(h[j] * glm::transpose(h0[j])), glm::quat_cast(expected)));
        ++compared;
      }
      const std::vector<glm::dquat> expected = test::OracleRetarget(oracle, cmu->motion->Frame(f));
      for (size_t j = 0; j < ts.size(); ++j)
        worst_oracle = std::max(worst_oracle, AngleBetween(ToGlmD(out.Frame(f)[j]), expected[j]));
    }
    EXPECT_GT(compared, 1000u);
    EXPECT_LT(worst, 1e-4) << target.label << ": radians";
    EXPECT_LT(worst_oracle, 1e-4) << target.label << ": radians";
    RecordProperty("worst_world_radians_" + target.label, testing::PrintToString(worst));
  }
}

// With alignment, the avatar's limbs take the capture's rest directions, and every mapped limb bone
// then points where the capture's does, in every frame.
TEST(GltfRetarget, CmuToAvatarWithAlignmentLimbBonesAgreeWithinOneDegree) {
  const Result<CharacterFile> cmu = LoadCharacter(test::Capture("01_01.bvh"));
  ASSERT_TRUE(cmu.ok()) << cmu.message();
  const Skeleton& source = cmu->skeleton;
  const std::vector<std::pair<const char*, const char*>> bones = {
      {"CorpseToArm.L", "Arm1.L"}, {"Arm1.L", "Arm2.L"}, {"Leg1.L", "Leg2.L"}, {"Leg2.L", "Foot.L"},
      {"CorpseToArm.R", "Arm1.R"}, {"Arm1.R", "Arm2.R"}, {"Leg1.R", "Leg2.R"}, {"Leg2.R", "Foot.R"}};
  for (const Target& target : Targets(source)) {
    const Skeleton& ts = target.file.skeleton;
    const Result<Retarget> rig = BuildRetarget(source, ts, target.map);
    ASSERT_TRUE(rig.ok()) << rig.message();
    const Motion out = RetargetClip(*rig, *cmu->motion);
    const glm::dmat3 c =
        ConversionMatrix(source.axes(), ts.axes()) / (ts.axes().units_per_meter / source.axes().units_per_meter);
    double worst = 0;
    for (size_t f = 0; f < out.frame_count(); f += 5) {
      const std::vector<glm::dvec3> sp =
          test::WorldPositions(source, test::ToDouble(cmu->motion->Frame(f)), glm::dvec3(0));
      const std::vector<glm::dvec3> tp = test::WorldPositions(ts, test::ToDouble(out.Frame(f)), glm::dvec3(0));
      for (const auto& [from, to] : bones) {
        const int a = ts.Find(from), b = ts.Find(to);
        ASSERT_GE(a, 0);
        ASSERT_GE(b, 0);
        const int sa = target.map.source_of_target[static_cast<size_t>(a)],
                  sb = target.map.source_of_target[static_cast<size_t>(b)];
        ASSERT_GE(sa, 0) << from;
        ASSERT_GE(sb, 0) << to;
        worst = std::max(worst, AngleDeg(tp[static_cast<size_t>(b)] - tp[static_cast<size_t>(a)],
                                         c * (sp[static_cast<size_t>(sb)] - sp[static_cast<size_t>(sa)])));
      }
    }
    EXPECT_LT(worst, 1.0) << target.label << ": degrees";
    RecordProperty("worst_bone_degrees_" + target.label, testing::PrintToString(worst));
    // Alignment does the work: the capture's rest thighs splay outwards, the avatar's hang straight.
    const RestPose sr = ComputeRestPose(source), tr = ComputeRestPose(ts);
    const int a = ts.Find("Leg1.L"), b = ts.Find("Leg2.L");
    const int sa = target.map.source_of_target[static_cast<size_t>(a)],
              sb = target.map.source_of_target[static_cast<size_t>(b)];
    EXPECT_GT(AngleDeg(tr.world_position[static_cast<size_t>(b)] - tr.world_position[static_cast<size_t>(a)],
                       c * (sr.world_position[static_cast<size_t>(sb)] - sr.world_position[static_cast<size_t>(sa)])),
              10.0);
  }
}

// ---------------------------------------------------------------------------------------------------
// Broken files: a clear error naming the file, never a crash.

TEST(GltfBroken, AssimpsBrokenFilesFailNamingTheFile) {
  struct Case {
    std::string file;
    std::string says;
  };
  const std::vector<Case> cases = {
      {"wrongTypes/badArray.gltf", ""},
      {"wrongTypes/badExtension.gltf", ""},
      {"wrongTypes/badNumber.gltf", ""},
      {"wrongTypes/badObject.gltf", ""},
      {"wrongTypes/badString.gltf", ""},
      {"wrongTypes/badUint.gltf", ""},
      {"IndexOutOfRange/IndexOutOfRange.gltf", "has no skin"},
      {"IndexOutOfRange/AllIndicesOutOfRange.gltf", "has no skin"},
      {"MissingBin/BoxTextured.gltf", "File not found"},
      {"RecursiveNodes/RecursiveNodes.gltf", "node 0 is its own ancestor (a cycle of children)"}};
  for (const Case& c : cases) {
    const std::string path = std::string(kAssimpGltf) + "/" + c.file;
    ASSERT_TRUE(std::filesystem::exists(path)) << path << " is missing: install Debian's assimp-testmodels";
    const Result<CharacterFile> file = LoadCharacter(path);
    ASSERT_FALSE(file.ok()) << path;
    EXPECT_EQ(file.message().rfind(path + ": ", 0), 0u) << file.message();
    EXPECT_TRUE(Contains(file.message(), c.says)) << file.message();
    RecordProperty(c.file, file.message());
  }
  const Result<CharacterFile> missing = LoadCharacter(std::string(kAssimpGltf) + "/MissingBin/BoxTextured.gltf");
  EXPECT_TRUE(Contains(missing.message(), "BoxTextured0.bin")) << missing.message();
}

// One skeleton, broken one way at a time.
TEST(GltfBroken, SyntheticFilesFailNamingTheNodeOrAccessor) {
  struct Case {
    std::string name;
    std::string json;
    std::string says;
  };
  std::vector<Case> cases;
  const std::string two = R"({"name":"a","children":[1]},{"name":"b","translation":[0,1,0]})";
  const auto with_ibm = [&](const std::vector<float>& ibm, const std::string& type, int component = 5126) {
    GltfWriter w;
    const int a = w.Add(ibm, type, component);
    return w.Json(two, R"({"joints":[0,1],"inverseBindMatrices":)" + std::to_string(a) + "}");
  };
  const std::vector<float> good = InverseBinds({glm::dmat4(1.0), Translation(0, 1, 0)});
  std::vector<float> singular = good;
  for (int e = 0; e < 12; ++e) singular[16 + static_cast<size_t>(e)] = 0.0f;
  std::vector<float> nan = good;
  nan[16 + 13] = std::nanf("");
  std::vector<float> mirror = good;
  mirror[16] = -1.0f;
  cases.push_back({"singular bind matrix", with_ibm(singular, "MAT4"),
                   "inverse bind matrix of joint 'b' (node 1 'b') is singular"});
  cases.push_back(
      {"NaN bind matrix", with_ibm(nan, "MAT4"), "inverse bind matrix of joint 'b' (node 1 'b') is not finite"});
  cases.push_back(
      {"mirroring bind matrix", with_ibm(mirror, "MAT4"), "inverse bind matrix of joint 'b' (node 1 'b') mirrors"});
  cases.push_back({"bind matrices as VEC4", with_ibm(good, "VEC4"),
                   "accessor 0 (inverse bind matrices of skin 0): type is VEC4, expected MAT4"});
  cases.push_back({"bind matrices as shorts", with_ibm(good, "MAT4", 5123),
                   "accessor 0 (inverse bind matrices of skin 0): components are unsigned short, expected float"});
  cases.push_back(
      {"too few bind matrices", with_ibm(InverseBinds({glm::dmat4(1.0)}), "MAT4"), "holds 1 matrices for 2 joints"});
  cases.push_back({"joint out of range", GltfWriter().Json(two, R"({"joints":[0,7]})"),
                   "skin 0: joint 1 is node 7, out of range (the file has 2 nodes)"});
  cases.push_back(
      {"joint twice", GltfWriter().Json(two, R"({"joints":[0,1,1]})"), "node 1 'b' is listed twice as a joint"});
  cases.push_back({"no joints", GltfWriter().Json(two, R"({"joints":[]})"), "skin 0 has no joints"});
  cases.push_back({"no skin", GltfWriter().Json(two, ""), "has no skin: a character is the joints of a skin"});
  cases.push_back(
      {"cycle", GltfWriter().Json(R"({"name":"a","children":[1]},{"name":"b","children":[0]})", R"({"joints":[0,1]})"),
       "is its own ancestor"});
  cases.push_back({"two parents",
                   GltfWriter().Json(R"({"name":"a","children":[2]},{"name":"b","children":[2]},{"name":"c"})",
                                     R"({"joints":[2]})"),
                   "node 2 'c' is a child of both node 0 'a' and node 1 'b'"});
  cases.push_back({"child out of range", GltfWriter().Json(R"({"name":"a","children":[9]})", R"({"joints":[0]})"),
                   "node 0 'a': child 9 is out of range"});
  cases.push_back({"zero rotation", GltfWriter().Json(R"({"name":"a","rotation":[0,0,0,0]})", R"({"joints":[0]})"),
                   "node 0 'a': rotation (0 0 0 0) is not a unit quaternion"});
  cases.push_back({"negative scale", GltfWriter().Json(R"({"name":"a","scale":[1,-1,1]})", R"({"joints":[0]})"),
                   "node 0 'a': scale (1 -1 1) is zero or negative"});
  cases.push_back({"short matrix", GltfWriter().Json(R"({"name":"a","matrix":[1,0,0,0]})", R"({"joints":[0]})"),
                   "node 0 'a': matrix is a list of 4 numbers, not 16"});
  cases.push_back(
      {"projective matrix",
       GltfWriter().Json(R"({"name":"a","matrix":[1,0,0,0, 0,1,0,0, 0,0,1,1, 0,0,0,1]})", R"({"joints":[0]})"),
       "node 0 'a': matrix is not an affine transform"});
  cases.push_back({"string in a translation",
                   GltfWriter().Json(R"({"name":"a","translation":[0,"x",0]})", R"({"joints":[0]})"),
                   "node 0 'a': translation is a list of 1 numbers, not 3"});
  cases.push_back({"overflowing number",
                   GltfWriter().Json(R"({"name":"a","translation":[0,1e999,0]})", R"({"joints":[0]})"),
                   "TinyGLTF cannot read it: [json.exception.out_of_range.406] number overflow"});
  cases.push_back({"not JSON", "{\"asset\": {\"version\": \"2.0\"", "TinyGLTF cannot read it"});
  {
    GltfWriter w;
    const int a = w.Add(good, "MAT4");
    w.SetAccessor(a, R"({"bufferView":5,"componentType":5126,"count":2,"type":"MAT4"})");
    cases.push_back({"bufferView out of range", w.Json(two, R"({"joints":[0,1],"inverseBindMatrices":0})"),
                     "accessor 0 (inverse bind matrices of skin 0): bufferView 5 is out of range (the file has 1)"});
  }
  {
    GltfWriter w;
    const int a = w.Add(good, "MAT4");
    w.SetAccessor(a, R"({"bufferView":0,"componentType":5126,"count":3,"type":"MAT4"})");
    cases.push_back({"count past the view", w.Json(two, R"({"joints":[0,1],"inverseBindMatrices":0})"),
                     "3 elements of 64 bytes (64 apart) from byte 0 do not fit in bufferView 0 (128 bytes)"});
  }
  {
    GltfWriter w;
    w.Add(good, "MAT4");
    w.SetView(0, R"({"buffer":0,"byteOffset":64,"byteLength":128})");
    cases.push_back({"view past the buffer", w.Json(two, R"({"joints":[0,1],"inverseBindMatrices":0})"),
                     "bufferView 0 (bytes 64 to 192) runs past the end of buffer 0 (128 bytes)"});
  }
  {
    GltfWriter w;
    w.Add(good, "MAT4");
    w.SetAccessor(0, R"({"componentType":5126,"count":2,"type":"MAT4"})");
    cases.push_back({"accessor without data", w.Json(two, R"({"joints":[0,1],"inverseBindMatrices":0})"),
                     "has no bufferView (and is not sparse)"});
  }
  const auto animated = [&](const std::vector<float>& times, const std::vector<float>& values, const std::string& type,
                            const std::string& sampler_extra, int sampler = 0, int node = 1) {
    GltfWriter w;
    const int t = w.Add(times, "SCALAR");
    const int v = w.Add(values, type);
    const std::string animation = R"({"name":"wave","channels":[{"sampler":)" + std::to_string(sampler) +
                                  R"(,"target":{"node":)" + std::to_string(node) +
                                  R"(,"path":"rotation"}}],"samplers":[{"input":)" + std::to_string(t) +
                                  R"(,"output":)" + std::to_string(v) + sampler_extra + "}]}";
    return w.Json(two, R"({"joints":[0,1]})", animation);
  };
  cases.push_back({"sampler out of range", animated({0, 1}, {0, 0, 0, 1, 0, 0, 0, 1}, "VEC4", "", 3),
                   "clip 'wave' channel 0: sampler 3 is out of range (the clip has 1)"});
  cases.push_back({"target out of range", animated({0, 1}, {0, 0, 0, 1, 0, 0, 0, 1}, "VEC4", "", 0, 8),
                   "clip 'wave' channel 0: target node 8 is out of range"});
  cases.push_back({"rotation as VEC3", animated({0, 1}, {0, 0, 0, 1, 0, 0}, "VEC3", ""),
                   "accessor 1 (clip 'wave' sampler 0 (node 1 'b' rotation) output): type is VEC3, expected VEC4"});
  cases.push_back(
      {"times going back", animated({0, 1, 0.5f}, {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}, "VEC4", ""),
       "clip 'wave' sampler 0 (node 1 'b' rotation): input accessor 0: key 2 time 0.5 comes before key 1's 1"});
  cases.push_back({"too few values", animated({0, 1}, {0, 0, 0, 1}, "VEC4", ""),
                   "clip 'wave' sampler 0 (node 1 'b' rotation): output accessor 1 has 1 values for 2 key times"});
  cases.push_back({"cubic with one value per key",
                   animated({0, 1}, {0, 0, 0, 1, 0, 0, 0, 1}, "VEC4", R"(,"interpolation":"CUBICSPLINE")"),
                   "(CUBICSPLINE needs 3 per key)"});
  cases.push_back({"unknown interpolation",
                   animated({0, 1}, {0, 0, 0, 1, 0, 0, 0, 1}, "VEC4", R"(,"interpolation":"SMOOTH")"),
                   "clip 'wave' sampler 0 (node 1 'b' rotation): unknown interpolation 'SMOOTH'"});
  cases.push_back({"NaN key", animated({0, 1}, {0, 0, 0, 1, 0, std::nanf(""), 0, 1}, "VEC4", ""),
                   "accessor 1 (clip 'wave' sampler 0 (node 1 'b' rotation) output): element 1 is not finite"});
  cases.push_back(
      {"zero rotation key", animated({0, 1}, {0, 0, 0, 1, 0, 0, 0, 0}, "VEC4", ""), "rotation key 1 is zero"});
  for (const Case& c : cases) {
    const Result<CharacterFile> file = Parse(c.json);
    ASSERT_FALSE(file.ok()) << c.name;
    EXPECT_EQ(file.message().rfind("synthetic.gltf: ", 0), 0u) << c.name << ": " << file.message();
    EXPECT_TRUE(Contains(file.message(), c.says)) << c.name << ": " << file.message();
  }
}

// A file's JSON nested 20 000 deep in a node's extras (40 KB) overflowed the stack inside TinyGLTF, which
// follows extras by recursion: the reader measures the nesting first, in .gltf and .glb alike.
TEST(GltfBroken, JsonNestedTwentyThousandDeepIsRefusedNamingTheFile) {
  const auto nested = [](size_t depth) { return std::string(depth, '[') + std::string(depth, ']'); };
  const auto file = [&](size_t depth) {
    return GltfWriter().Json(R"({"name":"a","extras":)" + nested(depth) + "}", R"({"joints":[0]})");
  };
  const Result<CharacterFile> deep = Parse(file(20000));
  ASSERT_FALSE(deep.ok());
  EXPECT_EQ(deep.message(), "synthetic.gltf: its JSON nests arrays and objects more than 512 deep; a glTF file is "
                            "read to at most that depth");
  const Result<CharacterFile> glb = ParseCharacter(WriteGlb(file(20000), std::nullopt), "synthetic.glb");
  ASSERT_FALSE(glb.ok());
  EXPECT_TRUE(Contains(glb.message(), "synthetic.glb: its JSON nests arrays and objects more than 512 deep"));
  // At the bound (the file, its nodes and the node are three more levels) the file still loads.
  const Result<CharacterFile> at_bound = Parse(file(kMaxJsonDepth - 3));
  EXPECT_TRUE(at_bound.ok()) << at_bound.message();
  EXPECT_FALSE(Parse(file(kMaxJsonDepth - 2)).ok());
}

TEST(GltfBroken, JsonWhoseTreeWouldPassTheLoadLimitIsRefused) {
  // 100 000 numbers in a node's extras: a tree of 19.2 MB and more by json_depth.h's measure.
  std::string numbers = "[0";
  for (int i = 1; i < 100000; ++i) numbers += ",0";
  const std::string json = GltfWriter().Json(R"({"name":"a","extras":)" + numbers + "]}", R"({"joints":[0]})");
  LoadOptions options;
  EXPECT_TRUE(Parse(json, options).ok());
  options.limits.bytes = 16 << 20;
  const Result<CharacterFile> refused = Parse(json, options);
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(Contains(refused.message(), "synthetic.gltf: its JSON of " + std::to_string(json.size()) + " bytes holds "))
      << refused.message();
  EXPECT_TRUE(Contains(refused.message(), "more than the load limit of 16 MiB (ANIMERA_MAX_LOAD_MB raises it"));
  // A long string costs its bytes, not a value per byte: a megabyte of it passes the same limit.
  const std::string text =
      GltfWriter().Json(R"({"name":"a","extras":")" + std::string(1 << 20, 'x') + R"("})", R"({"joints":[0]})");
  const Result<CharacterFile> string = Parse(text, options);
  EXPECT_TRUE(string.ok()) << string.message();
}

TEST(MeasureJson, CountsBracketsOutsideStringsOnly) {
  EXPECT_EQ(MeasureJson("").depth, 0u);
  EXPECT_EQ(MeasureJson("1").depth, 0u);
  EXPECT_EQ(MeasureJson(R"({"a":[1,{"b":[]}]})").depth, 4u);
  EXPECT_EQ(MeasureJson(R"({"a":"[[[{{{"})").depth, 1u);
  EXPECT_EQ(MeasureJson(R"({"a\"[[":"\\",  "b":[[]]})").depth, 3u);  // an escaped quote ends no string
  EXPECT_EQ(MeasureJson(R"([[]] [[[]]])").depth, 3u);
  EXPECT_EQ(MeasureJson("]]][[").depth, 2u);  // a stray close bracket never goes below zero
  EXPECT_EQ(MeasureJson(std::string(1000, '['), 10).depth, 11u);  // counting stops past `stop`
}

TEST(MeasureJson, CountsValuesBySeparatorsAndOpenings) {
  EXPECT_EQ(MeasureJson(R"({"a":[1,2,3],"b":"x,y:z"})").values, 7u);  // { [ : , , , :
  EXPECT_EQ(MeasureJson("[]").values, 1u);
  EXPECT_EQ(MeasureJson(R"("a,b,c")").values, 0u);
}

// A node's name may be a megabyte long: a message shows its first bytes, never the whole of it.
TEST(GltfBroken, AHugeNodeNameIsCutInTheMessage) {
  const std::string huge(1 << 20, 'n');
  const Result<CharacterFile> file =
      Parse(GltfWriter().Json(R"({"name":")" + huge + R"(","rotation":[0,0,0,0]})", R"({"joints":[0]})"));
  ASSERT_FALSE(file.ok());
  EXPECT_TRUE(Contains(file.message(), "node 0 " + QuotedName(huge) + ": rotation (0 0 0 0)")) << file.message().substr(0, 300);
  EXPECT_LT(file.message().size(), 400u);
}

// Cut short anywhere and with bytes changed at random, a VRM gives an error or a character, never a
// crash (run under the sanitizer build too).
TEST(GltfBroken, CutAndCorruptedVrmsNeverCrash) {
  const std::string bytes = ReadBytes(Vrm(0));
  size_t failed = 0, read = 0;
  for (size_t size = 0; size < bytes.size(); size += 1 + size / 3) {
    const Result<CharacterFile> file = ParseCharacter(std::string_view(bytes).substr(0, size), "cut.vrm");
    if (file.ok()) {
      ++read;
    } else {
      ++failed;
      EXPECT_EQ(file.message().rfind("cut.vrm: ", 0), 0u) << file.message();
    }
  }
  EXPECT_GT(failed, 10u);
  std::mt19937 random(20261215);
  const auto json_length = [&] {
    uint32_t n;
    std::memcpy(&n, bytes.data() + 12, 4);
    return static_cast<size_t>(n);
  }();
  for (int round = 0; round < 300; ++round) {
    std::string changed = bytes;
    // Mostly in the JSON chunk, where a changed digit moves an index or a length; some in the data.
    for (int k = 0; k < 4; ++k) {
      const size_t at = round % 3 == 0 ? random() % changed.size() : 20 + random() % json_length;
      changed[at] = static_cast<char>(round % 2 == 0 ? '0' + random() % 10 : random() % 256);
    }
    const Result<CharacterFile> file = ParseCharacter(changed, "changed.vrm");
    if (file.ok()) {
      ++read;
      EXPECT_FALSE(file->skeleton.empty());
    } else {
      EXPECT_EQ(file.message().rfind("changed.vrm: ", 0), 0u) << file.message();
    }
  }
  RecordProperty("read", std::to_string(read));
}

}  // namespace
}  // namespace animera
