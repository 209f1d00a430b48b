// SPDX-License-Identifier: MIT
// A JSON text's nesting depth, in one pass over its bytes (json_depth.h).
#include "io/json_depth.h"

#include <algorithm>

namespace animera {

size_t JsonDepth(std::string_view json, size_t stop) {
  size_t depth = 0, deepest = 0;
  bool in_string = false;
  for (size_t i = 0; i < json.size(); ++i) {
    const char c = json[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // the escaped byte, a quote or a backslash among them, ends nothing
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
      if (deepest > stop) break;
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return deepest;
}

}  // namespace animera
