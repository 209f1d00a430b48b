// SPDX-License-Identifier: MIT
//
// What assimp would allocate reading an FBX, measured from the file's own counts before assimp reads it,
// so a file that would take gigabytes is refused in milliseconds (docs/formats.md, "Limits"):
//   - every array's decoded size: a binary FBX's arrays declare their element count, and assimp sizes
//     its buffer by that count before it inflates a compressed array; an ASCII one's `*N` is reserved
//     the same way (counted here at 8 bytes an element, the widest);
//   - the animation keys assimp's converter makes: one for each key of a curve, and one more for every
//     180 degrees between two keys of a rotation curve (a curve jumping 1e23 degrees asks for 5e20).
//     Every curve is counted as if it were a rotation's, which only ever overcounts.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "base/result.h"
#include "io/formats.h"

namespace animera::fbx {

// The bytes one key is counted at: what assimp 5.2 keeps per key through its conversion, measured at
// about 70 (docs/formats.md).
inline constexpr uint64_t kBytesPerKey = 80;

struct FbxCost {
  uint64_t array_bytes = 0;     // every array, decoded
  uint64_t keys = 0;            // the animation keys the converter makes
  uint64_t largest_array = 0;   // bytes, decoded
  std::string largest_name;     // the record that holds it ("Vertices")
  uint64_t largest_offset = 0;  // the byte it starts at
  uint64_t bytes() const { return array_bytes + keys * kBytesPerKey; }
};

// The cost of reading `bytes`, binary or ASCII. A binary file whose records do not nest as FBX's do is
// measured as far as they do: assimp tokenizes the whole file first and refuses it before it decodes an
// array. A compressed curve that does not inflate counts its keys only.
FbxCost MeasureFbx(std::string_view bytes, uint64_t stop_at);

// An error naming `where`, the cost and the largest array, when the cost is over `limits`.
Status CheckFbxCost(std::string_view bytes, const LoadLimits& limits, const std::string& where);

}  // namespace animera::fbx
