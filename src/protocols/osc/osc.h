// SPDX-License-Identifier: MIT
//
// OSC 1.0 (opensoundcontrol.org/spec-1_0) read from and written to UDP datagrams, for the VMC protocol
// (Virtual Motion Capture: OSC over UDP). Pure code: no sockets, no allocation, no exceptions, O(size).
//
// The format, as read and written here (every integer big-endian, every item a multiple of 4 bytes):
//   - A string is its bytes, a NUL, then 0 to 3 more NULs to a multiple of 4. Padding must be zero.
//   - A message is an address (a string starting with '/'), a type tag string (',' then one tag per
//     argument) and the arguments, ending exactly after the last one. Tags and their bytes:
//       i int32  f float32  s string  b blob (int32 length, the bytes, zero padding)    OSC 1.0
//       h int64  t time tag  d float64  S symbol (a string)  c char (low byte of an int32)
//       r RGBA (uint32 0xRRGGBBAA)  m MIDI (uint32: port, status, data1, data2)
//       T true  F false  N nil  I infinitum  [ ] array begin and end: no bytes          extensions
//     Any other tag makes the message unreadable (its arguments' sizes are unknown).
//   - A bundle is "#bundle\0", a time tag, then elements: an int32 size (positive, a multiple of 4,
//     within the bundle) followed by a message or a bundle of exactly that size. A bundle directly in
//     the datagram is depth 1; depth kMaxBundleDepth is the deepest accepted.
//   - A time tag is NTP time: seconds since 1900 in the high 32 bits, the fraction in the low 32.
//     1 means "immediately". A nested bundle's time tag is not checked against its parent's.
//   - Floats are IEEE; NaN and infinities are read and written as they are (the caller decides).
#pragma once

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace animera::osc {

using TimeTag = uint64_t;
inline constexpr TimeTag kImmediately = 1;

inline constexpr size_t kMaxBundleDepth = 8;
inline constexpr size_t kMaxMessages = 4096;     // per datagram, bounding the visitor's work
inline constexpr size_t kBundleHeaderSize = 16;  // "#bundle\0" and the time tag
inline constexpr size_t kElementPrefixSize = 4;  // the size before each element of a bundle

// Bytes an OSC string or blob takes on the wire, padding (and a blob's length) included.
constexpr size_t StringSize(std::string_view s) { return (s.size() + 4) & ~size_t{3}; }
constexpr size_t BlobSize(size_t bytes) { return 4 + ((bytes + 3) & ~size_t{3}); }

// Bytes of a message: address, type tags (without ','), fixed-size arguments, plus `variable_bytes`,
// the caller's sum of StringSize or BlobSize over its 's', 'S' and 'b' arguments. Inside a bundle the
// element takes kElementPrefixSize more. For splitting content into bundles of at most N bytes.
size_t MessageSize(std::string_view address, std::string_view type_tags, size_t variable_bytes = 0);

// ---- Reading

enum class ReadResult : uint8_t {
  kOk,
  kEmpty,            // a zero-length datagram
  kNotOsc,           // a datagram or bundle element that is neither a message ('/') nor "#bundle\0"
  kTruncated,        // a string, argument, blob, bundle header or element size runs past its end
  kBadPadding,       // a non-zero padding byte after a string or a blob
  kBadTypeTags,      // type tags missing, not starting with ',', with an unknown tag or unbalanced [ ]
  kBadElementSize,   // a bundle element size that is negative, zero, not a multiple of 4 or too large
  kTrailingBytes,    // bytes after a message's last argument
  kTooDeep,          // bundles nested deeper than kMaxBundleDepth
  kTooManyMessages,  // more than kMaxMessages messages in one datagram
  kCount
};

std::string_view ReadResultName(ReadResult result);         // short, for a stats line: "padding"
std::string_view ReadResultDescription(ReadResult result);  // a sentence for people

struct ReadStatus {
  ReadResult result = ReadResult::kOk;
  size_t offset = 0;  // in the datagram, of the item at fault (the byte itself for padding and tags)
  bool ok() const { return result == ReadResult::kOk; }
};

namespace detail {
class Walker;
}

// A cursor over one message's arguments, in type tag order. Each Next* reads the next argument and
// advances if it has that tag; otherwise (another tag, or none left) it returns false and stays put.
// Views point into the datagram. Only the reader makes one, over arguments it has validated.
class Arguments {
 public:
  size_t remaining() const { return tags_.size(); }  // tags left, '[' and ']' included
  char next_tag() const { return tags_.empty() ? '\0' : tags_.front(); }

  bool NextInt(int32_t& out);                    // i
  bool NextFloat(float& out);                    // f
  bool NextString(std::string_view& out);        // s
  bool NextBlob(std::span<const uint8_t>& out);  // b
  bool NextInt64(int64_t& out);                  // h
  bool NextTimeTag(TimeTag& out);                // t
  bool NextDouble(double& out);                  // d
  bool NextSymbol(std::string_view& out);        // S
  bool NextChar(char& out);                      // c
  bool NextRgba(uint32_t& out);                  // r
  bool NextMidi(uint32_t& out);                  // m
  bool NextBool(bool& out);                      // T or F
  bool NextNil();                                // N
  bool NextInfinitum();                          // I
  bool NextArrayBegin();                         // [
  bool NextArrayEnd();                           // ]
  bool Skip();                                   // any one argument; false when none are left

 private:
  friend class detail::Walker;
  Arguments(std::string_view tags, const uint8_t* data) : tags_(tags), data_(data) {}
  const uint8_t* Take(char tag);  // the next argument's bytes if it has `tag`, advancing past it

  std::string_view tags_;
  const uint8_t* data_;
};

struct Message {
  std::string_view address;    // starts with '/'; a view into the datagram
  std::string_view type_tags;  // one per argument, without the leading ','
  TimeTag time_tag;            // of the innermost bundle holding the message; kImmediately outside one
};

class Visitor {
 public:
  virtual void OnMessage(const Message& message, Arguments arguments) = 0;

 protected:
  ~Visitor() = default;
};

// True when a datagram starts as OSC does: '/' (a message) or "#bundle\0" (a bundle). A cheap test of
// the first bytes, to tell OSC from other protocols (a FlatBuffers message starts with its root offset,
// a multiple of 4, so never with either); Read validates the rest.
bool LooksLikeOsc(std::span<const uint8_t> datagram);

// Validates the whole datagram, then, only if it is valid, calls the visitor for each message in order
// (depth first through nested bundles). A datagram that fails anywhere delivers nothing.
ReadStatus Read(std::span<const uint8_t> datagram, Visitor& visitor);
ReadStatus Validate(std::span<const uint8_t> datagram);

// The same with a callable: on_message(const Message&, Arguments).
template <class F>
  requires std::invocable<F&, const Message&, Arguments>
ReadStatus Read(std::span<const uint8_t> datagram, F&& on_message) {
  struct Adapter final : Visitor {
    explicit Adapter(F& callable) : f(callable) {}
    void OnMessage(const Message& message, Arguments arguments) override { f(message, arguments); }
    F& f;
  } adapter(on_message);
  return Read(datagram, static_cast<Visitor&>(adapter));
}

// ---- Writing

// Writes one datagram (a message, or a bundle of messages and bundles) into a caller's buffer. Once
// the buffer is out of room it sets overflowed() and every later call is a no-op, so a caller checks
// once at the end; the bytes are then incomplete and must not be sent. Misuse (an argument that does
// not match the type tags, an End without a Begin, a second datagram, bundles deeper than
// kMaxBundleDepth) is a programming error: asserted, and in a release build overflowed() is set.
//
// Each Add returns the offset in the buffer where the argument's value starts (0 after an overflow: no
// argument is ever at 0), so a datagram can be built once and its values rewritten in place each frame
// with PutFloat / PutInt.
class Writer {
 public:
  explicit Writer(std::span<uint8_t> buffer) : buffer_(buffer) {}

  void BeginBundle(TimeTag time_tag = kImmediately);
  void EndBundle();  // fills in the bundle's element size when it is nested

  // type_tags: without the leading ','; then one Add per tag that has bytes, in order. Tags without
  // bytes (T F N I [ ]) need no call.
  void BeginMessage(std::string_view address, std::string_view type_tags);
  size_t AddInt(int32_t value);
  size_t AddFloat(float value);
  size_t AddString(std::string_view value);  // no NUL inside
  size_t AddBlob(std::span<const uint8_t> value);
  size_t AddInt64(int64_t value);
  size_t AddTimeTag(TimeTag value);
  size_t AddDouble(double value);
  size_t AddSymbol(std::string_view value);  // no NUL inside
  size_t AddChar(char value);
  size_t AddRgba(uint32_t value);
  size_t AddMidi(uint32_t value);
  void EndMessage();

  size_t size() const { return size_; }
  bool overflowed() const { return overflowed_; }
  std::span<const uint8_t> bytes() const { return buffer_.first(size_); }
  void Clear();  // starts a new datagram in the same buffer

  static void PutInt(uint8_t* at, int32_t value);
  static void PutFloat(uint8_t* at, float value);

 private:
  static constexpr size_t kNoPrefix = ~size_t{0};  // the outermost packet has no element size

  uint8_t* Reserve(size_t bytes);  // null (and overflowed) when the buffer has no room
  bool Open(bool message);         // begins an element: its size prefix inside a bundle
  void Close(bool message);        // ends it, filling in the size prefix
  void WriteString(std::string_view s);
  void SkipTagsWithoutBytes();  // past T F N I [ ], which take no Add
  bool Expect(char tag);        // the next tag that takes an Add is `tag`; consumes it
  uint8_t* Argument(char tag, size_t bytes);
  size_t Add32(char tag, uint32_t value);
  size_t Add64(char tag, uint64_t value);
  size_t AddText(char tag, std::string_view value);
  void Fail();  // misuse: asserted in debug builds, an unusable datagram in release builds

  std::span<uint8_t> buffer_;
  size_t size_ = 0;
  bool overflowed_ = false;
  bool in_message_ = false;
  size_t depth_ = 0;                       // open elements, the message included
  size_t open_[kMaxBundleDepth + 1] = {};  // size prefix offsets of open elements
  size_t next_tag_ = 0;                    // the buffer offset of the next tag to add
};

}  // namespace animera::osc
