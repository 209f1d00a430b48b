// SPDX-License-Identifier: MIT
#include "protocols/axis/binary_frame.h"

#include <cstring>

namespace animera::axis {
namespace {

uint16_t U16(std::span<const uint8_t> b, size_t at) {
  uint16_t v = 0;
  std::memcpy(&v, b.data() + at, 2);  // little-endian, as the build requires
  return v;
}

uint32_t U32(std::span<const uint8_t> b, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

// The name in a char[32]: up to its first NUL.
std::string_view Name(std::span<const uint8_t> b, size_t at) {
  const char* text = reinterpret_cast<const char*>(b.data() + at);
  return std::string_view(text, strnlen(text, kMaxNameBytes));
}

bool Agrees(uint32_t disp, uint32_t reference, const ChannelLayout& layout) {
  return disp <= 1 && reference <= 1 && (disp == 1) == layout.displacement && (reference == 1) == layout.reference;
}

}  // namespace

bool StartsBinary(std::span<const uint8_t> bytes) { return bytes.size() >= 2 && bytes[0] == 0xFF && bytes[1] == 0xDD; }

size_t BinaryFrameLength(std::span<const uint8_t> header) { return kHeaderBytes + 4 * size_t{U16(header, 6)}; }

DropReason ReadBinaryHeader(std::span<const uint8_t> header, size_t bones, Frame& frame) {
  if (header.size() < kHeaderBytes || !StartsBinary(header) || header[62] != 0xFF || header[63] != 0xEE) {
    return DropReason::kAxisHeader;
  }
  if (header[5] != 1) return DropReason::kAxisVersion;
  // The u16 at 6 is DataCount in both layouts (sdk's u32 is never as large as 65536 here).
  if (!LayoutOfCount(bones, U16(header, 6), frame.layout)) return DropReason::kJointCountMismatch;
  const bool high_half_zero = header[8] == 0 && header[9] == 0;
  if (high_half_zero && Agrees(U32(header, 10), U32(header, 14), frame.layout)) {
    frame.form = Form::kBinarySdk;
    frame.avatar_index = U32(header, 18);
    frame.name = Name(header, 22);
    frame.numbered = false;
    frame.frame_index = 0;
  } else if (Agrees(header[8], header[9], frame.layout)) {
    frame.form = Form::kBinaryV11;
    frame.avatar_index = U32(header, 10);
    frame.name = Name(header, 14);
    frame.numbered = true;
    frame.frame_index = U32(header, 46);
  } else {
    return DropReason::kAxisHeader;
  }
  return DropReason::kNone;
}

DropReason ReadBinaryFrame(std::span<const uint8_t> bytes, size_t bones, std::span<float> values, Frame& frame) {
  if (const DropReason r = ReadBinaryHeader(bytes, bones, frame); r != DropReason::kNone) return r;
  const size_t count = ChannelCount(bones, frame.layout);
  if (bytes.size() != BinaryFrameLength(bytes)) return DropReason::kAxisLength;
  if (count > values.size()) return DropReason::kJointCountMismatch;
  std::memcpy(values.data(), bytes.data() + kHeaderBytes, 4 * count);  // the datagram need not be aligned for floats
  frame.values = values.first(count);
  return DropReason::kNone;
}

}  // namespace animera::axis
