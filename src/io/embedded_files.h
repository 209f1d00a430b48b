// SPDX-License-Identifier: MIT
//
// Files compiled into the binary (src/io/characters): the built-in characters kept as files (with "unity",
// io/builtin_characters.h), known by name to every command (io/formats.h), so `animera serve` works with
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
