// SPDX-License-Identifier: MIT
#include "protocols/rokoko/payload.h"

#include <cstring>

#include "protocols/rokoko/lz4_frame.h"

namespace animera::rokoko {
namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

}  // namespace

Payload::Payload() { Grow(kInitialText); }

void Payload::Grow(size_t capacity) {
  buffer_ = std::make_unique_for_overwrite<char[]>(capacity + kTextPadding);
  capacity_ = capacity;
}

bool Payload::IsLz4Frame(std::span<const uint8_t> d) {
  constexpr uint8_t kMagic[4] = {0x04, 0x22, 0x4D, 0x18};  // 0x184D2204, little-endian
  return d.size() >= 4 && std::memcmp(d.data(), kMagic, 4) == 0;
}

DropReason Payload::Read(std::span<const uint8_t> d, PaddedText& text) {
  size_t size = 0;
  if (IsLz4Frame(d)) {
    // A text that does not fit is read again into a buffer twice as large, up to kMaxText.
    Lz4Result r = DecompressLz4Frame(d, buffer_.get(), capacity_, size);
    while (r == Lz4Result::kTooLong && capacity_ < kMaxText) {
      Grow(2 * capacity_);
      r = DecompressLz4Frame(d, buffer_.get(), capacity_, size);
    }
    if (r != Lz4Result::kOk) return DropReason::kRokokoLz4;
  } else {
    if (d.size() > kMaxText) return DropReason::kTooLarge;  // not from a socket: UDP carries less
    while (d.size() > capacity_) Grow(2 * capacity_);
    std::memcpy(buffer_.get(), d.data(), d.size());
    size = d.size();
  }
  // JSON v3 is an object: anything else is not a Rokoko frame.
  const char* out = buffer_.get();
  size_t first = 0;
  while (first < size && IsSpace(out[first])) ++first;
  if (first == size || out[first] != '{') return DropReason::kRokokoNotRokoko;
  std::memset(buffer_.get() + size, 0, kTextPadding);  // what the parser may read past the end is always the same
  text = PaddedText{out, size, capacity_ + kTextPadding};
  return DropReason::kNone;
}

}  // namespace animera::rokoko
