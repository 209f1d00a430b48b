// SPDX-License-Identifier: MIT
//
// The GLB container of binary glTF (.glb, .vrm): a 12-byte header ("glTF", version 2, the total length),
// then chunks of a 4-byte length, a 4-byte type and the data: the JSON chunk first, then an optional
// binary ("BIN\0") chunk holding buffer 0. Little-endian, as every host this builds for is.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "base/result.h"

namespace animera {

// True for bytes that start with GLB's "glTF" magic.
bool IsGlb(std::string_view bytes);

// A GLB's chunks, pointing into the bytes they were read from.
struct GlbChunks {
  std::string_view json;
  std::optional<std::string_view> bin;  // the BIN chunk's data as stored (padding included); none: no chunk
};

// Reads the header and the chunks. Errors name `where`: not a GLB, a header whose length is not the
// file's (truncated), a first chunk that is not JSON, or a chunk that runs past the length. Chunks after
// the BIN chunk, which glTF says readers ignore, are ignored.
Result<GlbChunks> ReadGlb(std::string_view bytes, const std::string& where);

// The GLB of `json` (padded with spaces to 4 bytes) and, when given, `bin` (padded with zeros). The
// caller keeps the whole under 4 GiB, GLB's limit.
std::string WriteGlb(std::string_view json, std::optional<std::string_view> bin);

}  // namespace animera
