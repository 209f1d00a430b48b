// SPDX-License-Identifier: MIT
// The GLB container read and written (glb.h).
#include "io/glb.h"

#include <cstdint>
#include <cstring>

namespace animera {
namespace {

constexpr uint32_t kVersion = 2;
constexpr uint32_t kJsonChunk = 0x4E4F534A;  // "JSON"
constexpr uint32_t kBinChunk = 0x004E4942;   // "BIN\0"
constexpr size_t kHeader = 12, kChunkHeader = 8;

uint32_t ReadU32(std::string_view bytes, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, bytes.data() + at, 4);
  return v;
}

void AppendU32(std::string& out, uint32_t v) {
  char b[4];
  std::memcpy(b, &v, 4);
  out.append(b, 4);
}

size_t Padded(size_t size) { return (size + 3) / 4 * 4; }

}  // namespace

bool IsGlb(std::string_view bytes) { return bytes.substr(0, 4) == "glTF"; }

Result<GlbChunks> ReadGlb(std::string_view bytes, const std::string& where) {
  if (!IsGlb(bytes)) return MakeError(where + ": not a .glb (it does not start with \"glTF\")");
  if (bytes.size() < kHeader + kChunkHeader) {
    return MakeError(where + ": a .glb of " + std::to_string(bytes.size()) + " bytes, too short for its header and JSON chunk");
  }
  const uint64_t length = ReadU32(bytes, 8);
  if (length > bytes.size()) {
    return MakeError(where + ": truncated: its .glb header says " + std::to_string(length) + " bytes, the file has " +
                     std::to_string(bytes.size()));
  }
  // A chunk's data ends within the length the header gives, computed in 64 bits so a length near 4 GiB
  // cannot wrap.
  const auto chunk = [&](uint64_t at, const char* name) -> Result<std::string_view> {
    const uint64_t size = ReadU32(bytes, at);
    if (at + kChunkHeader + size > length) {
      return MakeError(where + ": its " + name + " chunk of " + std::to_string(size) + " bytes at byte " +
                       std::to_string(at) + " runs past the end of the .glb (" + std::to_string(length) + " bytes)");
    }
    return bytes.substr(at + kChunkHeader, size);
  };
  if (ReadU32(bytes, kHeader + 4) != kJsonChunk) return MakeError(where + ": a .glb whose first chunk is not JSON");
  Result<std::string_view> json = chunk(kHeader, "JSON");
  if (!json) return json.error();
  GlbChunks chunks{*json, std::nullopt};
  const uint64_t next = kHeader + kChunkHeader + json->size();
  if (next + kChunkHeader <= length && ReadU32(bytes, next + 4) == kBinChunk) {
    Result<std::string_view> bin = chunk(next, "BIN");
    if (!bin) return bin.error();
    chunks.bin = *bin;
  }
  return chunks;
}

std::string WriteGlb(std::string_view json, std::optional<std::string_view> bin) {
  const size_t json_padded = Padded(json.size());
  const size_t bin_padded = bin ? Padded(bin->size()) : 0;
  const size_t total = kHeader + kChunkHeader + json_padded + (bin ? kChunkHeader + bin_padded : 0);
  std::string out;
  out.reserve(total);
  out += "glTF";
  AppendU32(out, kVersion);
  AppendU32(out, static_cast<uint32_t>(total));
  AppendU32(out, static_cast<uint32_t>(json_padded));
  AppendU32(out, kJsonChunk);
  out += json;
  out.append(json_padded - json.size(), ' ');
  if (bin) {
    AppendU32(out, static_cast<uint32_t>(bin_padded));
    AppendU32(out, kBinChunk);
    out += *bin;
    out.append(bin_padded - bin->size(), '\0');
  }
  return out;
}

}  // namespace animera
