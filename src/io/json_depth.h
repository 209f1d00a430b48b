// SPDX-License-Identifier: MIT
//
// How deep a JSON text nests, measured without parsing it. TinyGLTF turns a file's JSON into values of
// its own by recursion (extras and extensions nest as deep as the file does), so a glTF nested twenty
// thousand deep overflows the stack inside it; the reader measures first and refuses such a file.
#pragma once

#include <cstddef>
#include <string_view>

namespace animera {

// The most arrays and objects a glTF's JSON may nest, one inside another. The glTF schema needs a
// dozen; the glTF writer's editor (gltf_json.cc) holds the same bound.
inline constexpr size_t kMaxJsonDepth = 512;

// The deepest nesting of arrays and objects in `json`, counting stopped once it passes `stop`.
// Brackets inside strings do not count (escapes are honoured); the text need not be valid JSON.
size_t JsonDepth(std::string_view json, size_t stop = kMaxJsonDepth);

}  // namespace animera
