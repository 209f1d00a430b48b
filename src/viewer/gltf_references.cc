// SPDX-License-Identifier: MIT
#include "viewer/gltf_references.h"

#include <algorithm>
#include <cctype>
#include <optional>

#include <nlohmann/json.hpp>

namespace animera::viewer {
namespace {

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::optional<std::string> PercentDecoded(std::string_view uri) {
  std::string out;
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] != '%') {
      out += uri[i];
      continue;
    }
    if (i + 2 >= uri.size() || HexValue(uri[i + 1]) < 0 || HexValue(uri[i + 2]) < 0) return std::nullopt;
    out += static_cast<char>(HexValue(uri[i + 1]) * 16 + HexValue(uri[i + 2]));
    i += 2;
  }
  return out;
}

// RFC 3986's scheme: a letter, then letters, digits, '+', '-' or '.', up to the first ':' before any '/'.
bool HasScheme(std::string_view uri) {
  const size_t colon = uri.find(':');
  if (colon == std::string_view::npos || colon == 0 || uri.find('/') < colon) return false;
  const auto scheme_char = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '+' || c == '-' || c == '.'; };
  return std::isalpha(static_cast<unsigned char>(uri[0])) && std::all_of(uri.begin(), uri.begin() + colon, scheme_char);
}

// The path beside the glTF that `uri` names, or none.
std::optional<std::string> FileBeside(std::string_view uri) {
  if (uri.empty() || uri.starts_with('/') || HasScheme(uri)) return std::nullopt;
  const std::optional<std::string> decoded = PercentDecoded(uri);
  if (!decoded || decoded->find_first_of(std::string_view("\\\0", 2)) != std::string::npos) return std::nullopt;
  std::string path;
  for (size_t begin = 0; begin <= decoded->size();) {
    const size_t end = std::min(decoded->find('/', begin), decoded->size());
    const std::string_view segment = std::string_view(*decoded).substr(begin, end - begin);
    if (segment.empty() || segment == "..") return std::nullopt;
    if (segment != ".") path += (path.empty() ? "" : "/") + std::string(segment);
    begin = end + 1;
  }
  if (path.empty()) return std::nullopt;
  return path;
}

}  // namespace

Result<std::vector<std::string>> GltfFileReferences(std::string_view gltf_json) {
  nlohmann::json gltf;
  try {
    gltf = nlohmann::json::parse(gltf_json);
  } catch (const nlohmann::json::parse_error& e) {
    return MakeError(e.what());
  }
  if (!gltf.is_object()) return MakeError("not a JSON object");
  std::vector<std::string> files;
  for (const char* list : {"buffers", "images"}) {
    const auto items = gltf.find(list);
    if (items == gltf.end() || !items->is_array()) continue;
    for (const nlohmann::json& item : *items) {
      if (!item.is_object() || !item.contains("uri") || !item.at("uri").is_string()) continue;
      const std::optional<std::string> file = FileBeside(item.at("uri").get<std::string>());
      if (file && std::find(files.begin(), files.end(), *file) == files.end()) files.push_back(*file);
    }
  }
  return files;
}

}  // namespace animera::viewer
