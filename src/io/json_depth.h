// SPDX-License-Identifier: MIT
//
// A JSON text's shape, measured without parsing it: how deep it nests and how many values it holds.
// TinyGLTF turns a file's JSON into values of its own by recursion (extras and extensions nest as deep as
// the file does), so a glTF nested twenty thousand deep overflows the stack inside it; and its tree costs
// far more per value than the text does. The reader measures first and refuses such a file.
#pragma once

#include <cstddef>
#include <string_view>

namespace animera {

// The most arrays and objects a glTF's JSON may nest, one inside another. The glTF schema needs a
// dozen; the glTF writer's editor (gltf_json.cc) holds the same bound.
inline constexpr size_t kMaxJsonDepth = 512;

// What TinyGLTF's tree of a JSON text takes, per value and per byte of the text (strings are copied):
// a 20 MB array of ten million numbers took `animera inspect` to 1.89 GB, 189 bytes a value.
inline constexpr size_t kJsonBytesPerValue = 192;
inline constexpr size_t kJsonBytesPerByte = 2;

struct JsonShape {
  size_t depth = 0;   // the deepest nesting of arrays and objects; counting stops once it passes `stop`
  size_t values = 0;  // arrays, objects and the items and members in them (commas and colons counted)
  size_t TreeBytes(size_t text_bytes) const { return values * kJsonBytesPerValue + text_bytes * kJsonBytesPerByte; }
};

// One pass over `json`: brackets, commas and colons inside strings do not count (escapes are honoured);
// the text need not be valid JSON.
JsonShape MeasureJson(std::string_view json, size_t stop = kMaxJsonDepth);

}  // namespace animera
