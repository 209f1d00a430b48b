// SPDX-License-Identifier: MIT
//
// The bytes of MVN's network stream (Xsens, "MVN real-time network streaming Protocol Specification",
// MV0305P rev. N): the 24-byte header every datagram starts with, and a big-endian reader for what
// follows. Everything on the wire is big-endian; strings are an i32 length and that many UTF-8 bytes,
// not terminated.
//
//   offset size  field
//        0    6  "MXTP" and the message type as two hex digits ("02" is type 0x02, "12" type 0x12)
//        6    4  sample counter, u32: +1 per sample (a sample is one pose of one character)
//       10    1  datagram counter: the index of this datagram in its sample, bit 7 set on the last
//       11    1  number of items (segments, points) in this datagram
//       12    4  time code, u32: milliseconds since MVN's recording clock started
//       16    1  character id
//       17    1  body segments (23), props (0-4), finger segments (0 or 40): from MVN 2019, also
//       18    1    in datagrams that carry no segments; 0 from older versions
//       19    1
//       20    2  reserved
//       22    2  payload size: the datagram's size less the header (0 from versions before rev. N)
#pragma once

#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>

#include "math/quat.h"
#include "protocols/drop_reason.h"

namespace animera::xsens {

inline constexpr size_t kHeaderSize = 24;
inline constexpr size_t kPoseItemSize = 32;  // types 02 and 05: i32 segment id, position xyz, quaternion w x y z

// The message types the decoder reads; any other is ignored (DropReason::kXsensType).
inline constexpr uint8_t kPoseQuaternion = 0x02;  // global segment poses, MVN's axes
inline constexpr uint8_t kPoseUnity = 0x05;       // local segment poses, Unity's axes and segment order
inline constexpr uint8_t kMeta = 0x12;            // `tag:value` lines: the character's name
inline constexpr uint8_t kScale = 0x13;           // the T-pose: segment origins and points
inline constexpr uint8_t kTimeCode = 0x25;        // "HH:MM:SS.mmm"

struct Header {
  uint8_t type = 0;
  uint32_t sample = 0;
  uint8_t part = 0;   // the datagram counter without its last-datagram bit
  bool last = false;  // bit 7 of the datagram counter
  uint8_t items = 0;
  uint32_t time_ms = 0;
  uint8_t character = 0;
  uint8_t body = 0, props = 0, fingers = 0;
};

// Reads the header of `datagram`; on success `payload` is what follows it. Returns kNone,
// kXsensNotXsens (no "MXTP" and two hex digits) or kXsensTruncated (shorter than the header, or a
// payload size other than the bytes that follow).
DropReason ReadHeader(std::span<const uint8_t> datagram, Header& header, std::span<const uint8_t>& payload);

// Reads big-endian values in turn; a read past the end fails, and every read after it.
class Reader {
 public:
  explicit Reader(std::span<const uint8_t> bytes) : bytes_(bytes) {}

  bool ok() const { return ok_; }
  size_t remaining() const { return ok_ ? bytes_.size() - at_ : 0; }

  uint8_t U8() { return static_cast<uint8_t>(Unsigned(1)); }
  uint16_t U16() { return static_cast<uint16_t>(Unsigned(2)); }
  uint32_t U32() { return static_cast<uint32_t>(Unsigned(4)); }
  int32_t I32() { return static_cast<int32_t>(U32()); }
  float F32() {
    const uint32_t bits = U32();
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
  }
  Vec3 Position() {
    const float x = F32(), y = F32(), z = F32();
    return Vec3(x, y, z);
  }
  // w, x, y, z on the wire; ours is x, y, z, w.
  Quat Rotation() {
    const float w = F32(), x = F32(), y = F32(), z = F32();
    return Quat{x, y, z, w};
  }
  // An i32 length and that many bytes; a negative length fails.
  std::string_view String() {
    const int32_t length = I32();
    if (length < 0 || static_cast<size_t>(length) > remaining()) ok_ = false;
    if (!ok_) return {};
    const std::string_view s(reinterpret_cast<const char*>(bytes_.data() + at_), static_cast<size_t>(length));
    at_ += static_cast<size_t>(length);
    return s;
  }
  std::string_view Bytes(size_t n) {
    if (n > remaining()) ok_ = false;
    if (!ok_) return {};
    const std::string_view s(reinterpret_cast<const char*>(bytes_.data() + at_), n);
    at_ += n;
    return s;
  }

 private:
  uint64_t Unsigned(size_t n) {
    if (n > remaining()) ok_ = false;
    if (!ok_) return 0;
    uint64_t v = 0;
    for (size_t i = 0; i < n; ++i) v = (v << 8) | bytes_[at_ + i];
    at_ += n;
    return v;
  }

  std::span<const uint8_t> bytes_;
  size_t at_ = 0;
  bool ok_ = true;
};

}  // namespace animera::xsens
