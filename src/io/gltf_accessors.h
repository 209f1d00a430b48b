// SPDX-License-Identifier: MIT
//
// glTF accessors read as typed, range-checked data: every index, type, byte range and stride checked
// against the model before a byte is read, because TinyGLTF checks little of it.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"
#include "io/gltf_context.h"

namespace animera::gltf {

// glTF's name of an accessor type ("SCALAR", "VEC3", "MAT4", ...).
std::string_view TypeName(int type);

// Reads accessor `index` as `type` elements into doubles, element after element. Only floats are
// taken, and, where `allow_normalized` (rotation keys), normalised (unsigned) bytes and shorts, as the
// glTF spec allows for animation outputs. Sparse accessors are applied. Every value must be finite,
// unless the caller checks that itself (to name what the value belongs to). `purpose` says in errors
// what the accessor is read for.
Result<std::vector<double>> ReadAccessor(const Context& c, int index, int type, bool allow_normalized,
                                         const std::string& purpose, bool check_finite = true);

}  // namespace animera::gltf
