// SPDX-License-Identifier: MIT
//
// NatNet's wire basics (docs/suits.md, "OptiTrack NatNet"; the reference notes' section 4): every message
// is a u16 message id, a u16 payload size and the payload, little-endian. The NatNet version (major,
// minor) decides the layout of model definitions and frames; Layout says what each version carries.
// Reader walks a payload without allocating: every read is bounds-checked, and the first one that does
// not fit fails it for good, so a parser checks once at the end.
#pragma once

#include <cstdint>
#include <cstring>
#include <optional>
#include <span>
#include <string_view>

#include "math/quat.h"

namespace animera::natnet {

inline constexpr uint16_t kCommandPort = 1510;  // Motive takes requests here
inline constexpr uint16_t kDataPort = 1511;     // and streams frames here (multicast or unicast)
inline constexpr std::string_view kDefaultGroup = "239.255.42.99";
inline constexpr size_t kHeaderSize = 4;

enum class MessageId : uint16_t {
  kConnect = 0,
  kServerInfo = 1,
  kRequest = 2,
  kResponse = 3,
  kRequestModelDef = 4,
  kModelDef = 5,
  kRequestFrameOfData = 6,
  kFrameOfData = 7,
  kMessageString = 8,
  kDisconnect = 9,
  kKeepAlive = 10,
  kUnrecognizedRequest = 100,
};

// The NatNet version of a stream: NAT_SERVERINFO's, or a listener's setting.
struct Version {
  uint8_t major = 0, minor = 0;
  friend bool operator==(const Version&, const Version&) = default;
  friend auto operator<=>(const Version&, const Version&) = default;
};

// The versions whose layouts we decode: 2.0 to 4.x (4.3 and later as 4.2: the SDK 4.3 samples know
// nothing newer).
inline bool Decodable(Version v) { return v.major >= 2 && v.major <= 4; }
// "M.m" (a digit or two each); nothing else.
std::optional<Version> ParseVersion(std::string_view text);

// What a version's model definitions and frames carry (NatNet SDK 4.3 PacketClient.cpp's version tests).
struct Layout {
  Version version;
  explicit Layout(Version v) : version(v) {}
  bool at_least(uint8_t major, uint8_t minor) const { return version >= Version{major, minor}; }
  // Frames.
  bool section_sizes() const { return at_least(4, 1); }         // an i32 byte count after each section's count
  bool rigid_body_markers() const { return !at_least(3, 0); }   // marker data inside rigid-body records
  bool mean_error() const { return at_least(2, 0); }
  bool tracking_params() const { return at_least(2, 6); }        // the i16 params after the mean error
  bool skeletons() const { return at_least(2, 1); }
  bool assets() const { return at_least(4, 1); }
  bool labeled_markers() const { return at_least(2, 3); }
  bool force_plates() const { return at_least(2, 9); }
  bool devices() const { return at_least(2, 11); }
  bool software_latency() const { return !at_least(3, 0); }     // an f32 before the timecode
  bool double_timestamp() const { return at_least(2, 7); }       // f64 (else f32)
  bool camera_timestamps() const { return at_least(3, 0); }      // three u64 after the timestamp
  // Model definitions.
  bool description_sizes() const { return at_least(4, 1); }      // an i32 byte size after each dataset's type
  bool bone_names() const { return at_least(2, 0); }
  bool rest_rotations() const { return at_least(4, 2); }
  bool description_markers() const { return at_least(3, 0); }
  bool marker_names() const { return at_least(4, 0); }
};

class Reader {
 public:
  explicit Reader(std::span<const uint8_t> bytes) : bytes_(bytes) {}

  bool ok() const { return ok_; }
  size_t offset() const { return at_; }
  size_t remaining() const { return ok_ ? bytes_.size() - at_ : 0; }
  bool at_end() const { return ok_ && at_ == bytes_.size(); }

  // Little-endian values (the build requires a little-endian host).
  template <typename T>
  T Get() {
    T value{};
    if (!Take(sizeof(T))) return value;
    std::memcpy(&value, bytes_.data() + at_ - sizeof(T), sizeof(T));
    return value;
  }
  int32_t I32() { return Get<int32_t>(); }
  float F32() { return Get<float>(); }
  Vec3 Position() {
    const float x = F32(), y = F32(), z = F32();
    return Vec3(x, y, z);
  }
  Quat Rotation() {  // x, y, z, w
    const float x = F32(), y = F32(), z = F32(), w = F32();
    return Quat{x, y, z, w};
  }
  // A count that must be at least 0 and at most `most`; fails the reader otherwise.
  uint32_t Count(uint32_t most) {
    const int32_t n = I32();
    if (n < 0 || static_cast<uint32_t>(n) > most) ok_ = false;
    return ok_ ? static_cast<uint32_t>(n) : 0;
  }
  // A 0-terminated string (without its terminator), inside the bytes.
  std::string_view String() {
    if (!ok_ || at_ == bytes_.size()) return ok_ = false, std::string_view();  // (memchr may not see a null pointer)
    const void* end = std::memchr(bytes_.data() + at_, 0, bytes_.size() - at_);
    if (end == nullptr) return ok_ = false, std::string_view();
    const size_t length = static_cast<size_t>(static_cast<const uint8_t*>(end) - (bytes_.data() + at_));
    const std::string_view s(reinterpret_cast<const char*>(bytes_.data() + at_), length);
    at_ += length + 1;
    return s;
  }
  // `n` bytes, or a span `count * size` long, checked for overflow.
  std::span<const uint8_t> Bytes(size_t n) {
    if (!Take(n)) return {};
    return bytes_.subspan(at_ - n, n);
  }
  // The bytes read since `from` (an earlier offset()).
  std::span<const uint8_t> Since(size_t from) const { return bytes_.subspan(from, at_ - from); }
  bool Skip(uint64_t count, uint64_t size) {
    if (size != 0 && count > bytes_.size() / size) return ok_ = false;
    return Take(static_cast<size_t>(count * size));
  }
  void Fail() { ok_ = false; }

 private:
  bool Take(size_t n) {
    if (!ok_ || n > bytes_.size() - at_) return ok_ = false;
    at_ += n;
    return true;
  }
  std::span<const uint8_t> bytes_;
  size_t at_ = 0;
  bool ok_ = true;
};

}  // namespace animera::natnet
