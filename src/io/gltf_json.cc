// SPDX-License-Identifier: MIT
// The written glTF file's JSON, edited with nlohmann-json (gltf_json.h).
#include "io/gltf_json.h"

#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/gltf_accessors.h"
#include "io/json_depth.h"

namespace animera::gltf {
namespace {

// Members keep the file's order: ordered_json, not json's sorted map.
using Json = nlohmann::ordered_json;

constexpr int kMaxDepth = static_cast<int>(kMaxJsonDepth);
constexpr std::string_view kDataUri = "data:application/octet-stream;base64,";

// The base file's JSON. A parse callback bounds the nesting: the parser itself never recurses, but the
// serializer does, so a hostile file nested a million deep would otherwise overflow the stack there.
Result<Json> Parse(std::string_view text, const std::string& where) {
  bool too_deep = false;
  const auto bound_depth = [&](int depth, Json::parse_event_t, Json&) {
    if (depth > kMaxDepth) too_deep = true;
    return !too_deep;
  };
  try {
    Json doc = Json::parse(text.begin(), text.end(), bound_depth);
    if (too_deep) return MakeError(where + ": its JSON is nested more than " + std::to_string(kMaxDepth) + " deep");
    return doc;
  } catch (const Json::exception& e) {
    return MakeError(where + ": its JSON cannot be read: " + e.what());
  }
}

size_t Base64Size(size_t bytes) { return (bytes + 2) / 3 * 4; }

// A data: URI of the bytes in base64 (RFC 4648, padded), sized once.
std::string DataUri(const std::vector<unsigned char>& data) {
  static constexpr char kDigits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out(kDataUri);
  const size_t start = out.size();
  out.resize(start + Base64Size(data.size()));
  char* p = out.data() + start;
  size_t i = 0;
  for (; i + 2 < data.size(); i += 3, p += 4) {
    const uint32_t v = (uint32_t{data[i]} << 16) | (uint32_t{data[i + 1]} << 8) | data[i + 2];
    p[0] = kDigits[v >> 18], p[1] = kDigits[(v >> 12) & 63], p[2] = kDigits[(v >> 6) & 63], p[3] = kDigits[v & 63];
  }
  if (i < data.size()) {
    const uint32_t v = (uint32_t{data[i]} << 16) | (i + 1 < data.size() ? uint32_t{data[i + 1]} << 8 : 0);
    p[0] = kDigits[v >> 18], p[1] = kDigits[(v >> 12) & 63];
    p[2] = i + 1 < data.size() ? kDigits[(v >> 6) & 63] : '=';
    p[3] = '=';
  }
  return out;
}

// The array member `key` of an object, made one when missing or not an array.
Json& ArrayMember(Json& object, const char* key) {
  Json& member = object[key];
  if (!member.is_array()) member = Json::array();
  return member;
}

// Puts what the model gained into the file's JSON: buffer 0 (now holding the new data; the binary chunk
// of a .glb, else a data: URI) and the other buffers (as data: URIs, so the output stands alone wherever
// it is written), images moved into buffer 0, animated nodes rewritten from a matrix to TRS, and the
// buffer views, accessors and animation appended after the file's own.
Status EditJson(Json& doc, const tinygltf::Model& model, const BaseCounts& base, bool binary, const std::string& where) {
  if (!doc.is_object()) return MakeError(where + ": its JSON is not an object");
  if (!model.buffers.empty()) {
    Json& buffers = ArrayMember(doc, "buffers");
    while (buffers.size() < model.buffers.size()) buffers.push_back(Json::object());
    for (size_t b = 0; b < model.buffers.size(); ++b) {
      Json& buffer = buffers[b];
      if (!buffer.is_object()) return MakeError(where + ": buffer " + std::to_string(b) + " is not an object");
      buffer["byteLength"] = model.buffers[b].data.size();
      if (b == 0 && binary) {
        buffer.erase("uri");
      } else {
        buffer["uri"] = DataUri(model.buffers[b].data);
      }
    }
  }
  if (const auto images = doc.find("images"); images != doc.end() && images->is_array()) {
    for (size_t i = 0; i < model.images.size() && i < images->size(); ++i) {
      Json& image = (*images)[i];
      if (model.images[i].bufferView < 0 || !image.is_object() || image.contains("bufferView")) continue;
      image.erase("uri");
      image["bufferView"] = model.images[i].bufferView;
      image["mimeType"] = model.images[i].mimeType;
    }
  }
  if (const auto nodes = doc.find("nodes"); nodes != doc.end() && nodes->is_array()) {
    for (size_t n = 0; n < model.nodes.size() && n < nodes->size(); ++n) {
      Json& node = (*nodes)[n];
      if (!model.nodes[n].matrix.empty() || !node.is_object() || !node.contains("matrix")) continue;
      node.erase("matrix");
      node["translation"] = model.nodes[n].translation;
      node["rotation"] = model.nodes[n].rotation;
      node["scale"] = model.nodes[n].scale;
    }
  }
  if (model.bufferViews.size() > base.views) {
    Json& out = ArrayMember(doc, "bufferViews");
    if (out.size() != base.views) return MakeError(where + ": its bufferViews are not the ones TinyGLTF read");
    for (size_t v = base.views; v < model.bufferViews.size(); ++v) {
      const tinygltf::BufferView& view = model.bufferViews[v];
      Json& j = out.emplace_back(Json::object());
      j["buffer"] = view.buffer;
      j["byteOffset"] = view.byteOffset;
      j["byteLength"] = view.byteLength;
      if (!view.name.empty()) j["name"] = view.name;
    }
  }
  if (model.accessors.size() > base.accessors) {
    Json& out = ArrayMember(doc, "accessors");
    if (out.size() != base.accessors) return MakeError(where + ": its accessors are not the ones TinyGLTF read");
    for (size_t a = base.accessors; a < model.accessors.size(); ++a) {
      const tinygltf::Accessor& accessor = model.accessors[a];
      Json& j = out.emplace_back(Json::object());
      j["bufferView"] = accessor.bufferView;
      if (accessor.byteOffset != 0) j["byteOffset"] = accessor.byteOffset;
      j["componentType"] = accessor.componentType;
      j["count"] = accessor.count;
      j["type"] = TypeName(accessor.type);
      if (!accessor.minValues.empty()) j["min"] = accessor.minValues;
      if (!accessor.maxValues.empty()) j["max"] = accessor.maxValues;
    }
  }
  if (model.animations.size() > base.animations) {
    Json& out = ArrayMember(doc, "animations");
    if (out.size() != base.animations) return MakeError(where + ": its animations are not the ones TinyGLTF read");
    for (size_t a = base.animations; a < model.animations.size(); ++a) {
      const tinygltf::Animation& animation = model.animations[a];
      Json& j = out.emplace_back(Json::object());
      j["name"] = animation.name;
      Json& channels = j["channels"] = Json::array();
      for (const tinygltf::AnimationChannel& c : animation.channels) {
        Json& channel = channels.emplace_back(Json::object());
        channel["sampler"] = c.sampler;
        Json& target = channel["target"] = Json::object();
        target["node"] = c.target_node;
        target["path"] = c.target_path;
      }
      Json& samplers = j["samplers"] = Json::array();
      for (const tinygltf::AnimationSampler& s : animation.samplers) {
        Json& sampler = samplers.emplace_back(Json::object());
        sampler["input"] = s.input;
        sampler["interpolation"] = s.interpolation;
        sampler["output"] = s.output;
      }
    }
  }
  return Ok{};
}

// The JSON of a new file holding the skeleton the model was made of (the writer's SkeletonModel): its
// asset, scene, nodes and skin; EditJson adds the rest.
Json SkeletonJson(const tinygltf::Model& model) {
  Json doc = Json::object();
  Json& asset = doc["asset"] = Json::object();
  asset["generator"] = model.asset.generator;
  asset["version"] = model.asset.version;
  doc["scene"] = 0;
  Json& scene = (doc["scenes"] = Json::array()).emplace_back(Json::object());
  if (!model.scenes[0].name.empty()) scene["name"] = model.scenes[0].name;
  scene["nodes"] = Json::array({0});
  Json& nodes = doc["nodes"] = Json::array();
  for (const tinygltf::Node& n : model.nodes) {
    Json& node = nodes.emplace_back(Json::object());
    node["name"] = n.name;
    if (!n.children.empty()) node["children"] = n.children;
    node["translation"] = n.translation;
    if (!n.rotation.empty()) node["rotation"] = n.rotation;
  }
  Json& skin = (doc["skins"] = Json::array()).emplace_back(Json::object());
  const tinygltf::Skin& s = model.skins[0];
  skin["name"] = s.name;
  skin["inverseBindMatrices"] = s.inverseBindMatrices;
  skin["skeleton"] = s.skeleton;
  skin["joints"] = s.joints;
  return doc;
}

}  // namespace

Result<std::string> GltfJson(const tinygltf::Model& model, std::optional<std::string_view> base_json,
                             const BaseCounts& base, bool binary, const std::string& where) {
  Json doc;
  if (base_json) {
    Result<Json> parsed = Parse(*base_json, where);
    if (!parsed) return parsed.error();
    doc = std::move(*parsed);
  } else {
    doc = SkeletonJson(model);
  }
  if (Status s = EditJson(doc, model, base, binary, where); !s) return s.error();

  // Written into a string sized once, so a clip's length changes the allocations not at all
  // (gltf_writer_test's AllocatesNothingPerKey): dump() would grow a string of its own as it writes.
  // The room: the data: URIs, and the base JSON with room to spare for indentation (every array item
  // on a line of its own).
  size_t room = 65536 + (base_json ? 4 * base_json->size() : 0);
  for (size_t b = binary ? 1 : 0; b < model.buffers.size(); ++b) {
    room += kDataUri.size() + Base64Size(model.buffers[b].data.size());
  }
  std::string text;
  text.reserve(room);
  // Names from a skeleton (a BVH joint's) may be any bytes: invalid UTF-8 is written as U+FFFD, so the
  // output is JSON a reader takes.
  nlohmann::detail::serializer<Json> serializer(nlohmann::detail::output_adapter<char>(text), ' ',
                                                Json::error_handler_t::replace);
  serializer.dump(doc, /*pretty_print=*/!binary, /*ensure_ascii=*/false, /*indent_step=*/binary ? 0 : 2);
  return text;
}

}  // namespace animera::gltf
