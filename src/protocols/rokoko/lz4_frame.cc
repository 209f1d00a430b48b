// SPDX-License-Identifier: MIT
#include "protocols/rokoko/lz4_frame.h"

#include <lz4.h>

#include <algorithm>
#include <climits>
#include <cstring>

namespace animera::rokoko {
namespace {

constexpr uint32_t kPrime1 = 0x9E3779B1u, kPrime2 = 0x85EBCA77u, kPrime3 = 0xC2B2AE3Du, kPrime4 = 0x27D4EB2Fu,
                   kPrime5 = 0x165667B1u;

uint32_t Read32(const uint8_t* p) {
  uint32_t v = 0;
  std::memcpy(&v, p, 4);  // little-endian, as the build requires
  return v;
}
uint32_t Rotl(uint32_t v, int r) { return (v << r) | (v >> (32 - r)); }
uint32_t Round(uint32_t acc, uint32_t input) { return Rotl(acc + input * kPrime2, 13) * kPrime1; }

constexpr uint8_t kMagic[4] = {0x04, 0x22, 0x4D, 0x18};
constexpr size_t kWindow = 64 * 1024;  // how far back a linked block may read

}  // namespace

uint32_t XxHash32(std::span<const uint8_t> bytes) {
  const uint8_t* p = bytes.data();
  const uint8_t* const end = p + bytes.size();
  uint32_t h = 0;
  if (bytes.size() >= 16) {
    uint32_t v1 = kPrime1 + kPrime2, v2 = kPrime2, v3 = 0, v4 = 0u - kPrime1;
    for (; end - p >= 16; p += 16) {
      v1 = Round(v1, Read32(p));
      v2 = Round(v2, Read32(p + 4));
      v3 = Round(v3, Read32(p + 8));
      v4 = Round(v4, Read32(p + 12));
    }
    h = Rotl(v1, 1) + Rotl(v2, 7) + Rotl(v3, 12) + Rotl(v4, 18);
  } else {
    h = kPrime5;
  }
  h += static_cast<uint32_t>(bytes.size());
  for (; end - p >= 4; p += 4) h = Rotl(h + Read32(p) * kPrime3, 17) * kPrime4;
  for (; p < end; ++p) h = Rotl(h + *p * kPrime5, 11) * kPrime1;
  h ^= h >> 15;
  h *= kPrime2;
  h ^= h >> 13;
  h *= kPrime3;
  h ^= h >> 16;
  return h;
}

Lz4Result DecompressLz4Frame(std::span<const uint8_t> frame, char* out, size_t capacity, size_t& size) {
  const uint8_t* f = frame.data();
  const size_t n = frame.size();
  if (n < 7 || std::memcmp(f, kMagic, 4) != 0) return Lz4Result::kCorrupt;
  // FLG: version 01, block independence, block checksum, content size, content checksum, reserved 0,
  // dictionary id. BD: reserved 0, the block maximum size 4..7, reserved 0.
  const uint8_t flg = f[4], bd = f[5];
  const int block_id = (bd >> 4) & 7;
  if ((flg >> 6) != 1 || (flg & 0x02) != 0 || (bd & 0x8F) != 0 || block_id < 4) return Lz4Result::kCorrupt;
  if ((flg & 0x01) != 0) return Lz4Result::kCorrupt;  // a dictionary we do not have
  const bool independent = (flg & 0x20) != 0, block_checksums = (flg & 0x10) != 0, sized = (flg & 0x08) != 0,
             content_checksum = (flg & 0x04) != 0;
  const size_t max_block = size_t{1} << (8 + 2 * block_id);  // 64 KiB, 256 KiB, 1 MiB, 4 MiB
  size_t at = 6;
  uint64_t content_size = 0;
  if (sized) {
    if (n < at + 8 + 1) return Lz4Result::kCorrupt;
    std::memcpy(&content_size, f + at, 8);
    at += 8;
  }
  if (((XxHash32(frame.subspan(4, at - 4)) >> 8) & 0xFF) != f[at]) return Lz4Result::kCorrupt;
  ++at;
  if (sized && content_size > capacity) return Lz4Result::kTooLong;

  size_t produced = 0;
  while (true) {
    if (n - at < 4) return Lz4Result::kCorrupt;
    const uint32_t word = Read32(f + at);
    at += 4;
    if (word == 0) break;  // the end mark
    const bool stored = (word >> 31) != 0;
    const size_t length = word & 0x7FFFFFFFu;
    if (length > max_block || n - at < length + (block_checksums ? 4 : 0)) return Lz4Result::kCorrupt;
    const uint8_t* block = f + at;
    if (block_checksums && XxHash32({block, length}) != Read32(block + length)) return Lz4Result::kCorrupt;
    at += length + (block_checksums ? 4 : 0);
    const size_t room = capacity - produced;
    if (stored) {
      if (length > room) return Lz4Result::kTooLong;
      std::memcpy(out + produced, block, length);
      produced += length;
      continue;
    }
    // A block decompresses to at most max_block; a failure with less room than that may be for want of room.
    const int limit = static_cast<int>(std::min({room, max_block, size_t{INT_MAX}}));
    const char* source = reinterpret_cast<const char*>(block);
    const size_t back = independent ? 0 : std::min(produced, kWindow);
    const int written = back == 0 ? LZ4_decompress_safe(source, out + produced, static_cast<int>(length), limit)
                                  : LZ4_decompress_safe_usingDict(source, out + produced, static_cast<int>(length), limit,
                                                                  out + produced - back, static_cast<int>(back));
    if (written < 0) return room < max_block ? Lz4Result::kTooLong : Lz4Result::kCorrupt;
    produced += static_cast<size_t>(written);
  }
  if (content_checksum) {
    if (n - at < 4) return Lz4Result::kCorrupt;
    if (XxHash32({reinterpret_cast<const uint8_t*>(out), produced}) != Read32(f + at)) return Lz4Result::kCorrupt;
    at += 4;
  }
  if (at != n || (sized && content_size != produced)) return Lz4Result::kCorrupt;
  size = produced;
  return Lz4Result::kOk;
}

}  // namespace animera::rokoko
