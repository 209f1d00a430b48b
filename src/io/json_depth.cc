// SPDX-License-Identifier: MIT
// A JSON text's nesting and value count, in one pass over its bytes (json_depth.h).
#include "io/json_depth.h"

#include <algorithm>

namespace animera {

JsonShape MeasureJson(std::string_view json, size_t stop) {
  JsonShape shape;
  size_t depth = 0;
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
      ++shape.values;
      shape.depth = std::max(shape.depth, ++depth);
      if (shape.depth > stop) break;
    } else if (c == ']' || c == '}') {
      if (depth > 0) --depth;
    } else if (c == ',' || c == ':') {
      ++shape.values;
    }
  }
  return shape;
}

}  // namespace animera
