// SPDX-License-Identifier: MIT
//
// A Rokoko datagram's JSON text, in one buffer reused from datagram to datagram. Studio sends each
// frame either as an LZ4 frame (magic 04 22 4D 18, lz4_frame.h), decompressed here, or as plain UTF-8
// JSON, copied here; either way the text ends up followed by kTextPadding bytes of slack, as simdjson's
// parser needs. Text longer than kMaxText is refused.
//
// Frame path: Read allocates nothing once the buffer has held a text as long. It starts at
// kInitialText and doubles, up to kMaxText, when a text does not fit.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "protocols/drop_reason.h"

namespace animera::rokoko {

inline constexpr size_t kInitialText = size_t{1} << 14;  // a frame of one actor is about 10 KB
inline constexpr size_t kMaxText = size_t{1} << 20;      // a scene of dozens of actors
inline constexpr size_t kTextPadding = 64;               // at least SIMDJSON_PADDING (scene_reader.cc checks)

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
  Payload(const Payload&) = delete;
  Payload& operator=(const Payload&) = delete;

  // The datagram's JSON text, valid until the next Read: kNone, or kRokokoNotRokoko (the bytes, or
  // the frame's text, do not start a JSON object), kRokokoLz4 (an LZ4 frame that is corrupt, cut short
  // or followed by more bytes, or whose text is longer than kMaxText).
  DropReason Read(std::span<const uint8_t> datagram, PaddedText& text);

  // True when the first four bytes are the LZ4 frame magic number.
  static bool IsLz4Frame(std::span<const uint8_t> datagram);

 private:
  void Grow(size_t capacity);

  std::unique_ptr<char[]> buffer_;  // capacity_ + kTextPadding bytes
  size_t capacity_ = 0;
};

}  // namespace animera::rokoko
