// SPDX-License-Identifier: MIT
//
// A Rokoko datagram's JSON text, in one buffer reused from datagram to datagram. Studio sends each
// frame either as an LZ4 frame (LZ4 Frame format, magic 04 22 4D 18), decompressed here with liblz4, or
// as plain UTF-8 JSON, copied here; either way the text ends up followed by kTextPadding bytes of
// slack, as simdjson's parser needs. Text longer than kMaxText is refused.
//
// Frame path: Read allocates nothing. The constructor allocates the buffer and the LZ4 context, and
// decompresses one frame of the largest block size LZ4 has, so that the context holds its largest
// buffers from the start instead of growing them when such a frame first comes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>

#include "protocols/drop_reason.h"

namespace animera::rokoko {

inline constexpr size_t kMaxText = size_t{1} << 20;  // a scene of dozens of actors; UDP carries at most 64 KiB
inline constexpr size_t kTextPadding = 64;           // at least SIMDJSON_PADDING (scene_reader.cc checks)

// The text of the last datagram read: `size` bytes at `data`, with `capacity - size` bytes after them
// that may be read.
struct PaddedText {
  const char* data = nullptr;
  size_t size = 0;
  size_t capacity = 0;
};

class Payload {
 public:
  Payload();
  ~Payload();
  Payload(const Payload&) = delete;
  Payload& operator=(const Payload&) = delete;

  // The datagram's JSON text, valid until the next Read: kNone, or kRokokoNotRokoko (the bytes, or
  // the frame's text, do not start a JSON object), kRokokoLz4 (an LZ4 frame that fails to decompress,
  // is cut short, has bytes after its end or decompresses to more than kMaxText).
  DropReason Read(std::span<const uint8_t> datagram, PaddedText& text);

  // True when the first four bytes are the LZ4 frame magic number.
  static bool IsLz4Frame(std::span<const uint8_t> datagram);

 private:
  struct Lz4;
  std::unique_ptr<Lz4> lz4_;
  std::unique_ptr<char[]> buffer_;  // kMaxText + kTextPadding bytes
};

}  // namespace animera::rokoko
