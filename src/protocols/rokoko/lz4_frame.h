// SPDX-License-Identifier: MIT
//
// One LZ4 frame decompressed into a caller's buffer (LZ4 Frame format, lz4/lz4 doc/lz4_Frame_format.md):
// magic 04 22 4D 18, a frame descriptor (FLG, BD, optional content size, header checksum), data blocks
// (a 4-byte little-endian size, its high bit set for a block stored as it is; optional block checksums),
// an end mark of four zero bytes and an optional content checksum. The checksums are xxHash32, seed 0,
// and are verified; the blocks are decompressed with liblz4's block functions straight into the buffer,
// linked blocks reading the text before them there. Frames that need a dictionary are refused.
//
// Frame path: allocation-free; liblz4's frame functions are not used, as their context allocates
// buffers for the largest block size a frame declares.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace animera::rokoko {

enum class Lz4Result {
  kOk,
  kCorrupt,  // not a frame we can read: a bad descriptor, checksum, block or end, or bytes after it
  kTooLong,  // its text does not fit the buffer (or a block fails to decompress where the buffer is the limit)
};

// Decompresses `frame`, which must be exactly one frame, into `out` (capacity bytes); `size` is the
// text's length when kOk.
Lz4Result DecompressLz4Frame(std::span<const uint8_t> frame, char* out, size_t capacity, size_t& size);

// xxHash32 of `bytes` with seed 0, as LZ4 frames checksum with.
uint32_t XxHash32(std::span<const uint8_t> bytes);

}  // namespace animera::rokoko
