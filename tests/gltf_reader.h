// SPDX-License-Identifier: MIT
//
// A small glTF reader and writer for the glTF and VRM tests (gltf_*test.cc): its own JSON parser, base64
// and GLB chunks, matrices, and the synthetic files the tests write. It shares no code with
// src/io/gltf.cc or TinyGLTF, so the values it expects are independent of the loader's.
#pragma once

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

namespace animera::gltf_test {

constexpr const char* kAvatar = ANIMERA_AVATAR_GLTF;
constexpr const char* kAssimpGltf = "/usr/share/assimp/models/glTF2";

inline std::string Vrm(int version) {
  return std::string(ANIMERA_GENERATED_DIR) + (version == 0 ? "/avatar_vrm0.vrm" : "/avatar_vrm1.vrm");
}

inline std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

inline bool Contains(const std::string& text, std::string_view part) { return text.find(part) != std::string::npos; }

inline std::string AllWarnings(const CharacterFile& file) {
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

inline std::string Base64Decode(std::string_view text) {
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

inline std::string Base64Encode(std::string_view bytes) {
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

inline glm::dquat RotationOf(const glm::dmat4& m) {
  const glm::dmat3 r(glm::normalize(glm::dvec3(m[0])), glm::normalize(glm::dvec3(m[1])),
                     glm::normalize(glm::dvec3(m[2])));
  return glm::normalize(glm::quat_cast(r));
}

inline double AngleDeg(glm::dvec3 a, glm::dvec3 b) {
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
inline std::vector<float> InverseBinds(const std::vector<glm::dmat4>& worlds) {
  std::vector<float> out;
  for (const glm::dmat4& w : worlds) {
    const glm::dmat4 inverse = glm::inverse(w);
    for (int e = 0; e < 16; ++e) out.push_back(static_cast<float>(inverse[e / 4][e % 4]));
  }
  return out;
}

inline glm::dmat4 Translation(double x, double y, double z) {
  glm::dmat4 m(1.0);
  m[3] = glm::dvec4(x, y, z, 1.0);
  return m;
}

inline glm::dquat AxisAngle(double degrees, glm::dvec3 axis) {
  return glm::angleAxis(degrees / 57.29577951308232, glm::normalize(axis));
}

inline Result<CharacterFile> Parse(const std::string& json, const LoadOptions& options = {}) {
  return ParseCharacter(json, "synthetic.gltf", options);
}

}  // namespace animera::gltf_test
