// SPDX-License-Identifier: MIT
#include "protocols/rokoko/scene_reader.h"

#include <simdjson.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <unordered_map>

namespace animera::rokoko {

namespace od = simdjson::ondemand;
static_assert(kTextPadding >= simdjson::SIMDJSON_PADDING);

namespace {
// The rokoko skeleton's joint names (its static storage) and indices.
using JointNames = std::unordered_map<std::string_view, uint8_t>;
}  // namespace

struct SceneReader::Parser {
  od::parser parser{kMaxText};
  JointNames joints;
};

namespace {

constexpr size_t kMaxDepth = 32;  // a v3 frame nests 7 deep

// A value of the wrong type, or one that is not there, is a layout the frame does not have; anything
// else simdjson reports is text that is not JSON.
DropReason Failed(simdjson::error_code e) {
  return e == simdjson::INCORRECT_TYPE || e == simdjson::NO_SUCH_FIELD ? DropReason::kRokokoLayout : DropReason::kRokokoJson;
}

// Converting a double beyond float's range is undefined: such a number is counted as not finite instead.
bool ToFloat(double v, float& out) {
  if (!(std::abs(v) <= static_cast<double>(FLT_MAX))) return false;
  out = static_cast<float>(v);
  return true;
}

// An object of numbers named by single letters (`letters`: "xyz" or "xyzw"), each required.
DropReason ReadLetters(od::value& value, std::string_view letters, double* out) {
  od::object object;
  if (const auto e = value.get_object().get(object)) return Failed(e);
  unsigned seen = 0;
  for (auto field : object) {
    std::string_view key;
    if (const auto e = field.unescaped_key().get(key)) return Failed(e);
    const size_t at = key.size() == 1 ? letters.find(key[0]) : std::string_view::npos;
    if (at == std::string_view::npos) continue;
    od::value number;
    if (const auto e = field.value().get(number)) return Failed(e);
    if (const auto e = number.get_double().get(out[at])) return Failed(e);
    seen |= 1u << at;
  }
  return seen == (1u << letters.size()) - 1 ? DropReason::kNone : DropReason::kRokokoLayout;
}

DropReason ReadBool(od::value& value, bool& out) {
  if (const auto e = value.get_bool().get(out)) return Failed(e);
  return DropReason::kNone;
}

DropReason ReadMeta(od::value& value, ActorFrame& a) {
  od::object object;
  if (const auto e = value.get_object().get(object)) return Failed(e);
  for (auto field : object) {
    std::string_view key;
    if (const auto e = field.unescaped_key().get(key)) return Failed(e);
    bool* flag = key == "hasBody"         ? &a.has_body
                 : key == "hasGloves"     ? &a.has_gloves
                 : key == "hasLeftGlove"  ? &a.has_left_glove
                 : key == "hasRightGlove" ? &a.has_right_glove
                 : key == "hasFace"       ? &a.has_face
                                          : nullptr;
    if (flag == nullptr) continue;
    od::value v;
    if (const auto e = field.value().get(v)) return Failed(e);
    if (const DropReason r = ReadBool(v, *flag); r != DropReason::kNone) return r;
  }
  return DropReason::kNone;
}

DropReason ReadDimensions(od::value& value, ActorFrame& a) {
  od::object object;
  if (const auto e = value.get_object().get(object)) return Failed(e);
  for (auto field : object) {
    std::string_view key;
    if (const auto e = field.unescaped_key().get(key)) return Failed(e);
    double* length = key == "hipHeight" ? &a.hip_height : key == "totalHeight" ? &a.total_height : nullptr;
    if (length == nullptr) continue;
    od::value v;
    if (const auto e = field.value().get(v)) return Failed(e);
    if (const auto e = v.get_double().get(*length)) return Failed(e);
  }
  return DropReason::kNone;
}

// One joint: its rotation, and for the hip its position too.
DropReason ReadJoint(od::value& value, size_t joint, ActorFrame& a) {
  od::object object;
  if (const auto e = value.get_object().get(object)) return Failed(e);
  bool rotation = false, position = joint != 0;
  for (auto field : object) {
    std::string_view key;
    if (const auto e = field.unescaped_key().get(key)) return Failed(e);
    const bool is_rotation = key == "rotation";
    if (!is_rotation && (key != "position" || joint != 0)) continue;
    od::value v;
    if (const auto e = field.value().get(v)) return Failed(e);
    double n[4] = {};
    if (const DropReason r = ReadLetters(v, is_rotation ? "xyzw" : "xyz", n); r != DropReason::kNone) return r;
    if (is_rotation) {
      Quat& q = a.world[joint];
      a.finite = a.finite && ToFloat(n[0], q.x) && ToFloat(n[1], q.y) && ToFloat(n[2], q.z) && ToFloat(n[3], q.w);
      rotation = true;
    } else {
      a.finite = a.finite && ToFloat(n[0], a.hip_position.x) && ToFloat(n[1], a.hip_position.y) && ToFloat(n[2], a.hip_position.z);
      position = true;
    }
  }
  return rotation && position ? DropReason::kNone : DropReason::kRokokoLayout;
}

DropReason ReadBody(const JointNames& joints, od::value& value, ActorFrame& a) {
  od::object object;
  if (const auto e = value.get_object().get(object)) return Failed(e);
  for (auto field : object) {
    std::string_view key;
    if (const auto e = field.unescaped_key().get(key)) return Failed(e);
    const auto it = joints.find(key);
    if (it == joints.end()) continue;  // the toe ends and finger tips, and names we do not know
    const uint64_t bit = uint64_t{1} << it->second;
    a.repeated = a.repeated || (a.present & bit) != 0;
    a.present |= bit;
    od::value v;
    if (const auto e = field.value().get(v)) return Failed(e);
    if (const DropReason r = ReadJoint(v, it->second, a); r != DropReason::kNone) return r;
  }
  return DropReason::kNone;
}

DropReason ReadActor(const JointNames& joints, od::value& value, ActorFrame& a) {
  a = ActorFrame{};
  od::object object;
  if (const auto e = value.get_object().get(object)) return Failed(e);
  bool named = false, meta = false;
  for (auto field : object) {
    std::string_view key;
    if (const auto e = field.unescaped_key().get(key)) return Failed(e);
    if (key != "name" && key != "meta" && key != "dimensions" && key != "body") continue;
    od::value v;
    if (const auto e = field.value().get(v)) return Failed(e);
    DropReason r = DropReason::kNone;
    if (key == "name") {
      if (const auto e = v.get_string().get(a.name)) return Failed(e);
      named = true;
    } else if (key == "meta") {
      r = ReadMeta(v, a);
      meta = true;
    } else if (key == "dimensions") {
      r = ReadDimensions(v, a);
    } else {
      r = ReadBody(joints, v, a);
    }
    if (r != DropReason::kNone) return r;
  }
  return named && meta ? DropReason::kNone : DropReason::kRokokoLayout;
}

}  // namespace

SceneReader::SceneReader(size_t max_actors) : parser_(std::make_unique<Parser>()), actors_(max_actors + 1) {
  const Skeleton& skeleton = RokokoSkeleton();
  for (size_t j = 0; j < skeleton.size(); ++j) parser_->joints.emplace(skeleton[j].name, static_cast<uint8_t>(j));
  // On failure every Read tries again, and reports the text as not parsed.
  const simdjson::error_code allocated = parser_->parser.allocate(kInitialText, kMaxDepth);
  (void)allocated;
}

SceneReader::~SceneReader() = default;

DropReason SceneReader::Read(const PaddedText& text, SceneFrame& scene) {
  scene = SceneFrame{};
  // The parser grows as Payload's buffer does, doubling, so that texts a little longer each time do
  // not each allocate (simdjson would allocate for the exact length).
  od::parser& parser = parser_->parser;
  if (text.size > parser.capacity()) {
    size_t capacity = std::max(parser.capacity(), kInitialText);
    while (capacity < text.size) capacity *= 2;
    if (parser.allocate(std::min(capacity, kMaxText), kMaxDepth) != simdjson::SUCCESS) return DropReason::kRokokoJson;
  }
  od::document doc;
  if (const auto e = parser.iterate(simdjson::padded_string_view(text.data, text.size, text.capacity)).get(doc)) {
    return Failed(e);
  }
  od::object root;
  if (const auto e = doc.get_object().get(root)) return Failed(e);
  bool versioned = false, v3 = false, trackers = false, has_fps = false, has_scene = false;
  size_t read = 0;
  const size_t capacity = actors_.size() - 1;
  for (auto field : root) {
    std::string_view key;
    if (const auto e = field.unescaped_key().get(key)) return Failed(e);
    if (key == "trackers") {
      trackers = true;
      continue;
    }
    if (key != "version" && key != "fps" && key != "scene") continue;
    od::value v;
    if (const auto e = field.value().get(v)) return Failed(e);
    if (key == "version") {
      // A float in Studio's serializer: 3 and 3.0 are v3, as the Blender plugin's integer part reads them.
      double version = 0;
      const auto e = v.get_double().get(version);
      if (e && e != simdjson::INCORRECT_TYPE) return Failed(e);
      versioned = true;
      v3 = !e && version >= 3 && version < 4;
    } else if (key == "fps") {
      if (const auto e = v.get_double().get(scene.fps)) return Failed(e);
      has_fps = true;
    } else {
      od::object s;
      if (const auto e = v.get_object().get(s)) return Failed(e);
      bool timestamp = false, actors = false;
      for (auto sf : s) {
        std::string_view skey;
        if (const auto e = sf.unescaped_key().get(skey)) return Failed(e);
        if (skey != "timestamp" && skey != "actors" && skey != "props") continue;
        od::value sv;
        if (const auto e = sf.value().get(sv)) return Failed(e);
        if (skey == "timestamp") {
          if (const auto e = sv.get_double().get(scene.timestamp)) return Failed(e);
          timestamp = true;
          continue;
        }
        od::array list;
        if (const auto e = sv.get_array().get(list)) return Failed(e);
        const bool is_actors = skey == "actors";
        if (is_actors) {
          read = 0;  // a key given twice: its last value counts
          scene.actors_sent = 0;
          actors = true;
        } else {
          scene.props = 0;
        }
        for (auto element : list) {
          od::value item;
          if (const auto e = element.get(item)) return Failed(e);
          if (!is_actors) {
            ++scene.props;  // not read: skipped
            continue;
          }
          ActorFrame& into = read < capacity ? actors_[read++] : actors_.back();
          if (const DropReason r = ReadActor(parser_->joints, item, into); r != DropReason::kNone) return r;
          ++scene.actors_sent;
        }
      }
      if (!timestamp || !actors) return DropReason::kRokokoLayout;
      has_scene = true;
    }
  }
  // Nothing may follow the object: at the end, the document has no location left.
  const char* after = nullptr;
  if (doc.current_location().get(after) != simdjson::OUT_OF_BOUNDS) return DropReason::kRokokoJson;
  if (trackers || !versioned || !v3) return DropReason::kRokokoVersion;
  if (!has_fps || !has_scene) return DropReason::kRokokoLayout;
  scene.actors = std::span<const ActorFrame>(actors_.data(), read);
  return DropReason::kNone;
}

}  // namespace animera::rokoko
