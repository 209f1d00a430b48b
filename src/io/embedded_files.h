// SPDX-License-Identifier: MIT
//
// Files compiled into the binary (src/io/characters): the built-in rigs that make `animera serve` work with
// no configuration at all.
#pragma once

#include <span>
#include <string_view>

namespace animera {

struct EmbeddedFile {
  std::string_view name;      // e.g. "humanik.skel"
  std::string_view contents;
};

std::span<const EmbeddedFile> EmbeddedFiles();

}  // namespace animera
