// SPDX-License-Identifier: MIT
//
// Reads one Rokoko Studio JSON v3 frame into plain numbers, with simdjson's On-Demand API: one parser,
// reused for every datagram, allocated for kInitialText bytes of text and doubled (up to kMaxText) when
// a longer text comes.
//
//   { "version": 3, "fps": 60,
//     "scene": { "timestamp": 12.345,
//       "actors": [ { "name", "color", "meta": { "hasGloves", "hasLeftGlove", "hasRightGlove", "hasBody",
//                     "hasFace" }, "dimensions": { "totalHeight", "hipHeight" },
//                     "body": { "<joint>": { "position": {x, y, z}, "rotation": {x, y, z, w} }, ... },
//                     "face": { ... } } ],
//       "props": [ ... ] } }
//
// Required: version (a number, 3 <= version < 4, and no top-level "trackers", which marks Studio 1's
// v2.5 data), fps, scene, its timestamp and actors, each actor's name and meta. Optional: the meta's
// flags (absent: false), dimensions, body, props. Keys are matched in any order; unknown keys and the
// values we do not use (color, face, the props' contents, joints' positions other than the hip's, the
// toe ends and finger tips) are skipped: On-Demand checks their brackets and strings, not their numbers.
// Body keys are the built-in rokoko skeleton's joint names (rig/rokoko_skeleton.h).
//
// Frame path: Read throws nothing (simdjson's error codes only) and allocates nothing once the parser has
// read a text as long.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "math/quat.h"
#include "protocols/drop_reason.h"
#include "protocols/rokoko/payload.h"
#include "rig/rokoko_skeleton.h"

namespace animera::rokoko {

// One actor of a frame.
struct ActorFrame {
  std::string_view name;  // unescaped; valid until the reader's next Read
  // meta
  bool has_body = false, has_gloves = false, has_left_glove = false, has_right_glove = false, has_face = false;
  // dimensions, metres; 0 where not given
  double hip_height = 0, total_height = 0;
  uint64_t present = 0;    // bit j: body gave joint j of the rokoko skeleton
  bool repeated = false;   // body gave some joint twice
  bool finite = true;      // every number read fits a float
  std::array<Quat, kRokokoJoints> world{};  // joint j's world rotation, where present (as sent: x, y, z, w)
  Vec3 hip_position{0.0f};                  // when the hip is present: its world position
};
static_assert(kRokokoJoints <= 64, "present is a 64-bit mask");

struct SceneFrame {
  double fps = 0;
  double timestamp = 0;   // scene.timestamp, seconds
  size_t props = 0;       // entries of scene.props
  size_t actors_sent = 0; // entries of scene.actors; the first `actors.size()` of them are read
  std::span<const ActorFrame> actors;
};

class SceneReader {
 public:
  // Reads up to max_actors actors per frame; the rest are checked and counted in actors_sent.
  explicit SceneReader(size_t max_actors);
  ~SceneReader();
  SceneReader(const SceneReader&) = delete;
  SceneReader& operator=(const SceneReader&) = delete;

  // kNone and `scene` filled (valid until the next Read), or kRokokoJson (the text does not parse,
  // or has more after its object), kRokokoVersion, kRokokoLayout.
  DropReason Read(const PaddedText& text, SceneFrame& scene);

 private:
  struct Parser;
  std::unique_ptr<Parser> parser_;
  std::vector<ActorFrame> actors_;  // max_actors + 1: the last one reads the actors beyond
};

}  // namespace animera::rokoko
