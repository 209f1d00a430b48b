// SPDX-License-Identifier: MIT
//
// What every part of the glTF reader shares: the model being read, the file's name that begins every
// message, the warnings, and the text those messages are made of.
#pragma once

#include <tiny_gltf.h>

#include <cstdio>
#include <string>
#include <vector>

#include "base/result.h"
#include "base/text_reader.h"

namespace animera::gltf {

// Appends every part to one string (avoids GCC 12's false -Wrestrict on `"text" + string`).
template <class... Parts>
std::string Cat(const Parts&... parts) {
  std::string out;
  (out += ... += parts);
  return out;
}

inline std::string Num(double value, int digits = 4) {
  char text[48];
  std::snprintf(text, sizeof text, "%.*g", digits, value);
  return text;
}

inline std::string Deg(double radians) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f deg", radians * 57.29577951308232);
  return text;
}

inline std::string Str(size_t n) { return std::to_string(n); }
inline std::string Str(int n) { return std::to_string(n); }

// Lists at most `limit` items, then says how many more there are.
inline std::string List(const std::vector<std::string>& items, size_t limit = 12) {
  std::string out;
  for (size_t i = 0; i < items.size() && i < limit; ++i) out += Cat(i == 0 ? "" : ", ", items[i]);
  if (items.size() > limit) out += Cat(" and ", Str(items.size() - limit), " more");
  return out;
}

struct Context {
  const tinygltf::Model& model;
  const std::string& where;
  std::vector<std::string>& warnings;

  Error Fail(const std::string& what) const { return MakeError(Cat(where, ": ", what)); }
  void Warn(const std::string& what) const { warnings.push_back(Cat(where, ": ", what)); }

  std::string NodeLabel(int node) const {
    if (node < 0 || node >= static_cast<int>(model.nodes.size())) return Cat("node ", Str(node));
    const std::string& name = model.nodes[node].name;
    return name.empty() ? Cat("node ", Str(node)) : Cat("node ", Str(node), " ", QuotedName(name));
  }
  std::string SkinLabel(int skin) const {
    const std::string& name = model.skins[skin].name;
    return name.empty() ? Cat("skin ", Str(skin)) : Cat("skin ", QuotedName(name));
  }
};

}  // namespace animera::gltf
