// SPDX-License-Identifier: MIT
//
// The viewer's page (src/viewer/page: HTML, plain JavaScript modules, CSS), compiled into the binary
// so an installed `animera` serves it with no file at hand. three.js is not among them: it is served
// from Debian's libjs-three (viewer.h).
#pragma once

#include <span>
#include <string_view>

namespace animera::viewer {

struct PageFile {
  std::string_view name;  // e.g. "viewer.js"
  std::string_view contents;
};

std::span<const PageFile> PageFiles();
// The file of that name, or null.
inline const PageFile* FindPageFile(std::string_view name) {
  for (const PageFile& f : PageFiles()) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

}  // namespace animera::viewer
