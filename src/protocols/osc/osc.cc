// SPDX-License-Identifier: MIT
#include "protocols/osc/osc.h"

#include <algorithm>
#include <bit>
#include <cassert>
#include <cstring>

namespace animera::osc {
namespace {

constexpr int kVariable = -1;  // s S b: the size is in the bytes
constexpr int kUnknown = -2;

constexpr int TagSize(char tag) {
  switch (tag) {
    case 'i': case 'f': case 'c': case 'r': case 'm': return 4;
    case 'h': case 't': case 'd': return 8;
    case 'T': case 'F': case 'N': case 'I': case '[': case ']': return 0;
    case 's': case 'S': case 'b': return kVariable;
    default: return kUnknown;
  }
}

uint32_t Get32(const uint8_t* p) {
  return uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | uint32_t{p[3]};
}
uint64_t Get64(const uint8_t* p) { return uint64_t{Get32(p)} << 32 | Get32(p + 4); }

void Put32(uint8_t* p, uint32_t v) {
  p[0] = static_cast<uint8_t>(v >> 24);
  p[1] = static_cast<uint8_t>(v >> 16);
  p[2] = static_cast<uint8_t>(v >> 8);
  p[3] = static_cast<uint8_t>(v);
}
void Put64(uint8_t* p, uint64_t v) {
  Put32(p, static_cast<uint32_t>(v >> 32));
  Put32(p + 4, static_cast<uint32_t>(v));
}

constexpr size_t Pad4(size_t n) { return (n + 3) & ~size_t{3}; }

// The size of an argument in bytes the reader has already validated.
size_t ValidatedSize(char tag, const uint8_t* p) {
  switch (tag) {
    case 's': case 'S': return StringSize(reinterpret_cast<const char*>(p));
    case 'b': return BlobSize(Get32(p));
    default: return static_cast<size_t>(TagSize(tag));
  }
}

struct Text {
  std::string_view name, description;
};

constexpr Text kTexts[] = {
    {"ok", "a valid OSC datagram"},
    {"empty", "an empty datagram"},
    {"not-osc", "a datagram or bundle element that is neither an OSC message nor a bundle"},
    {"truncated", "a string, argument or bundle element that runs past the end of its packet"},
    {"padding", "a non-zero padding byte after a string or blob"},
    {"type-tags", "a message whose type tags are missing, lack the ',' or hold an unknown tag"},
    {"element-size", "a bundle element size that is not positive, not a multiple of 4 or too large"},
    {"trailing", "a message with bytes after its last argument"},
    {"too-deep", "bundles nested deeper than the limit"},
    {"too-many", "more messages in one datagram than the limit"},
};
static_assert(std::size(kTexts) == static_cast<size_t>(ReadResult::kCount));

}  // namespace

size_t MessageSize(std::string_view address, std::string_view type_tags, size_t variable_bytes) {
  size_t size = StringSize(address) + Pad4(type_tags.size() + 2) + variable_bytes;
  for (const char tag : type_tags) size += static_cast<size_t>(std::max(TagSize(tag), 0));
  return size;
}

std::string_view ReadResultName(ReadResult result) { return kTexts[static_cast<size_t>(result)].name; }
std::string_view ReadResultDescription(ReadResult result) {
  return kTexts[static_cast<size_t>(result)].description;
}

// ---- Reading

namespace detail {

// One pass over a datagram: validating only (no visitor), or delivering one already validated. Both
// passes run the same checks, so delivery cannot disagree with validation; the second pass costs
// another O(size), cheaper than keeping a list of messages without allocating.
class Walker {
 public:
  Walker(std::span<const uint8_t> datagram, Visitor* visitor) : datagram_(datagram), visitor_(visitor) {}

  ReadStatus Run() {
    if (datagram_.empty()) return {ReadResult::kEmpty, 0};
    ReadPacket(datagram_.data(), datagram_.data() + datagram_.size(), 0, kImmediately);
    return status_;
  }

 private:
  bool Fail(ReadResult result, const uint8_t* at) {
    status_ = {result, static_cast<size_t>(at - datagram_.data())};
    return false;
  }

  // A message or a bundle filling [p, end), inside `depth` bundles.
  bool ReadPacket(const uint8_t* p, const uint8_t* end, size_t depth, TimeTag time_tag) {
    if (*p == '/') return ReadMessage(p, end, time_tag);
    if (end - p >= 8 && std::memcmp(p, "#bundle", 8) == 0) return ReadBundle(p, end, depth + 1);
    return Fail(ReadResult::kNotOsc, p);
  }

  bool ReadBundle(const uint8_t* p, const uint8_t* end, size_t depth) {
    if (depth > kMaxBundleDepth) return Fail(ReadResult::kTooDeep, p);
    if (end - p < static_cast<ptrdiff_t>(kBundleHeaderSize)) return Fail(ReadResult::kTruncated, p);
    const TimeTag time_tag = Get64(p + 8);
    for (p += kBundleHeaderSize; p != end;) {
      if (end - p < 4) return Fail(ReadResult::kTruncated, p);
      const auto size = static_cast<int32_t>(Get32(p));
      if (size <= 0 || size % 4 != 0 || size > end - p - 4) return Fail(ReadResult::kBadElementSize, p);
      if (!ReadPacket(p + 4, p + 4 + size, depth, time_tag)) return false;
      p += 4 + size;
    }
    return true;
  }

  bool ReadMessage(const uint8_t* p, const uint8_t* end, TimeTag time_tag) {
    if (++messages_ > kMaxMessages) return Fail(ReadResult::kTooManyMessages, p);
    std::string_view address, tags;
    if (!ReadString(p, end, address)) return false;
    // OSC 1.0 asks receivers to tolerate a missing type tag string from old senders; no VMC sender
    // omits it, and without it the arguments cannot be read, so it is an error here.
    if (p == end || *p != ',') return Fail(ReadResult::kBadTypeTags, p);
    const uint8_t* const tags_at = p + 1;
    if (!ReadString(p, end, tags)) return false;
    tags.remove_prefix(1);
    const uint8_t* const arguments = p;
    int arrays = 0;
    for (size_t i = 0; i < tags.size(); ++i) {
      const char tag = tags[i];
      if (tag == '[') ++arrays;
      if (tag == ']' && --arrays < 0) return Fail(ReadResult::kBadTypeTags, tags_at + i);
      const int size = TagSize(tag);
      if (size == kUnknown) return Fail(ReadResult::kBadTypeTags, tags_at + i);
      if (tag == 'b') {
        if (!ReadBlob(p, end)) return false;
      } else if (size == kVariable) {
        std::string_view ignored;
        if (!ReadString(p, end, ignored)) return false;
      } else {
        if (end - p < size) return Fail(ReadResult::kTruncated, p);
        p += size;
      }
    }
    if (arrays != 0) return Fail(ReadResult::kBadTypeTags, tags_at - 1);
    if (p != end) return Fail(ReadResult::kTrailingBytes, p);
    if (visitor_ != nullptr) visitor_->OnMessage({address, tags, time_tag}, Arguments(tags, arguments));
    return true;
  }

  // Reads the string at p and advances past its padding.
  bool ReadString(const uint8_t*& p, const uint8_t* end, std::string_view& out) {
    const auto* nul = static_cast<const uint8_t*>(std::memchr(p, 0, static_cast<size_t>(end - p)));
    if (nul == nullptr) return Fail(ReadResult::kTruncated, p);
    const std::string_view s(reinterpret_cast<const char*>(p), static_cast<size_t>(nul - p));
    if (StringSize(s) > static_cast<size_t>(end - p)) return Fail(ReadResult::kTruncated, p);
    if (!ZeroPadding(nul + 1, p + StringSize(s))) return false;
    out = s;
    p += StringSize(s);
    return true;
  }

  bool ReadBlob(const uint8_t*& p, const uint8_t* end) {
    // A negative length reads as a huge unsigned one, so it fails as running past the end. Comparing
    // before padding keeps BlobSize from wrapping where size_t is 32 bits.
    if (end - p < 4) return Fail(ReadResult::kTruncated, p);
    const size_t length = Get32(p), room = static_cast<size_t>(end - p) - 4;
    if (length > room || Pad4(length) > room) return Fail(ReadResult::kTruncated, p);
    if (!ZeroPadding(p + 4 + length, p + BlobSize(length))) return false;
    p += BlobSize(length);
    return true;
  }

  bool ZeroPadding(const uint8_t* p, const uint8_t* end) {
    for (; p != end; ++p) {
      if (*p != 0) return Fail(ReadResult::kBadPadding, p);
    }
    return true;
  }

  std::span<const uint8_t> datagram_;
  Visitor* visitor_;  // null while validating
  size_t messages_ = 0;
  ReadStatus status_;
};

}  // namespace detail

ReadStatus Validate(std::span<const uint8_t> datagram) { return detail::Walker(datagram, nullptr).Run(); }

ReadStatus Read(std::span<const uint8_t> datagram, Visitor& visitor) {
  const ReadStatus status = Validate(datagram);
  if (status.ok()) detail::Walker(datagram, &visitor).Run();
  return status;
}

const uint8_t* Arguments::Take(char tag) {
  if (tags_.empty() || tags_.front() != tag) return nullptr;
  const uint8_t* at = data_;
  data_ += ValidatedSize(tag, at);
  tags_.remove_prefix(1);
  return at;
}

bool Arguments::NextInt(int32_t& out) {
  const uint8_t* at = Take('i');
  if (at != nullptr) out = static_cast<int32_t>(Get32(at));
  return at != nullptr;
}

bool Arguments::NextFloat(float& out) {
  const uint8_t* at = Take('f');
  if (at != nullptr) out = std::bit_cast<float>(Get32(at));
  return at != nullptr;
}

bool Arguments::NextString(std::string_view& out) {
  const uint8_t* at = Take('s');
  if (at != nullptr) out = reinterpret_cast<const char*>(at);
  return at != nullptr;
}

bool Arguments::NextBlob(std::span<const uint8_t>& out) {
  const uint8_t* at = Take('b');
  if (at != nullptr) out = {at + 4, Get32(at)};
  return at != nullptr;
}

bool Arguments::NextInt64(int64_t& out) {
  const uint8_t* at = Take('h');
  if (at != nullptr) out = static_cast<int64_t>(Get64(at));
  return at != nullptr;
}

bool Arguments::NextTimeTag(TimeTag& out) {
  const uint8_t* at = Take('t');
  if (at != nullptr) out = Get64(at);
  return at != nullptr;
}

bool Arguments::NextDouble(double& out) {
  const uint8_t* at = Take('d');
  if (at != nullptr) out = std::bit_cast<double>(Get64(at));
  return at != nullptr;
}

bool Arguments::NextSymbol(std::string_view& out) {
  const uint8_t* at = Take('S');
  if (at != nullptr) out = reinterpret_cast<const char*>(at);
  return at != nullptr;
}

bool Arguments::NextChar(char& out) {
  const uint8_t* at = Take('c');
  if (at != nullptr) out = static_cast<char>(at[3]);
  return at != nullptr;
}

bool Arguments::NextRgba(uint32_t& out) {
  const uint8_t* at = Take('r');
  if (at != nullptr) out = Get32(at);
  return at != nullptr;
}

bool Arguments::NextMidi(uint32_t& out) {
  const uint8_t* at = Take('m');
  if (at != nullptr) out = Get32(at);
  return at != nullptr;
}

bool Arguments::NextBool(bool& out) {
  if (next_tag() != 'T' && next_tag() != 'F') return false;
  out = next_tag() == 'T';
  return Skip();
}

bool Arguments::NextNil() { return Take('N') != nullptr; }
bool Arguments::NextInfinitum() { return Take('I') != nullptr; }
bool Arguments::NextArrayBegin() { return Take('[') != nullptr; }
bool Arguments::NextArrayEnd() { return Take(']') != nullptr; }
bool Arguments::Skip() { return !tags_.empty() && Take(tags_.front()) != nullptr; }

// ---- Writing

void Writer::Clear() { *this = Writer(buffer_); }

void Writer::PutInt(uint8_t* at, int32_t value) { Put32(at, static_cast<uint32_t>(value)); }
void Writer::PutFloat(uint8_t* at, float value) { Put32(at, std::bit_cast<uint32_t>(value)); }

void Writer::Fail() {
  assert(false && "osc::Writer misuse: see the contract in osc.h");
  overflowed_ = true;
}

uint8_t* Writer::Reserve(size_t bytes) {
  if (overflowed_ || bytes > buffer_.size() - size_) {
    overflowed_ = true;
    return nullptr;
  }
  uint8_t* at = buffer_.data() + size_;
  size_ += bytes;
  return at;
}

bool Writer::Open(bool message) {
  if (overflowed_) return false;
  if (in_message_ || (depth_ == 0 && size_ != 0) || (!message && depth_ == kMaxBundleDepth)) {
    Fail();
    return false;
  }
  const size_t prefix = depth_ == 0 ? kNoPrefix : size_;
  if (prefix != kNoPrefix && Reserve(kElementPrefixSize) == nullptr) return false;
  open_[depth_++] = prefix;
  in_message_ = message;
  return true;
}

void Writer::Close(bool message) {
  if (overflowed_) return;
  if (depth_ == 0 || in_message_ != message) return Fail();
  const size_t prefix = open_[--depth_];
  in_message_ = false;
  if (prefix != kNoPrefix) PutInt(buffer_.data() + prefix, static_cast<int32_t>(size_ - prefix - kElementPrefixSize));
}

void Writer::BeginBundle(TimeTag time_tag) {
  if (!Open(false)) return;
  if (uint8_t* at = Reserve(kBundleHeaderSize)) {
    std::memcpy(at, "#bundle", 8);
    Put64(at + 8, time_tag);
  }
}

void Writer::EndBundle() { Close(false); }

void Writer::BeginMessage(std::string_view address, std::string_view type_tags) {
  bool known = true;
  for (const char tag : type_tags) known = known && TagSize(tag) != kUnknown;
  if (address.empty() || address.front() != '/' || address.find('\0') != std::string_view::npos || !known) {
    if (!overflowed_) Fail();
    return;
  }
  if (!Open(true)) return;
  WriteString(address);
  uint8_t* at = Reserve(Pad4(type_tags.size() + 2));
  if (at == nullptr) return;
  at[0] = ',';
  std::memcpy(at + 1, type_tags.data(), type_tags.size());
  std::memset(at + 1 + type_tags.size(), 0, Pad4(type_tags.size() + 2) - type_tags.size() - 1);
  next_tag_ = static_cast<size_t>(at + 1 - buffer_.data());
}

void Writer::EndMessage() {
  if (overflowed_) return;
  if (!in_message_) return Fail();
  SkipTagsWithoutBytes();
  if (buffer_[next_tag_] != 0) return Fail();  // an argument with bytes was never added
  Close(true);
}

void Writer::WriteString(std::string_view s) {
  if (s.find('\0') != std::string_view::npos) return Fail();
  uint8_t* at = Reserve(StringSize(s));
  if (at == nullptr) return;
  std::memcpy(at, s.data(), s.size());
  std::memset(at + s.size(), 0, StringSize(s) - s.size());
}

void Writer::SkipTagsWithoutBytes() {
  // BeginMessage wrote the tag string into the buffer ending in a NUL, which stops this.
  while (buffer_[next_tag_] != 0 && TagSize(static_cast<char>(buffer_[next_tag_])) == 0) ++next_tag_;
}

bool Writer::Expect(char tag) {
  if (overflowed_) return false;
  if (!in_message_) {
    Fail();
    return false;
  }
  SkipTagsWithoutBytes();
  if (buffer_[next_tag_] != static_cast<uint8_t>(tag)) {
    Fail();
    return false;
  }
  ++next_tag_;
  return true;
}

uint8_t* Writer::Argument(char tag, size_t bytes) { return Expect(tag) ? Reserve(bytes) : nullptr; }

size_t Writer::Add32(char tag, uint32_t value) {
  uint8_t* at = Argument(tag, 4);
  if (at == nullptr) return 0;
  Put32(at, value);
  return static_cast<size_t>(at - buffer_.data());
}

size_t Writer::Add64(char tag, uint64_t value) {
  uint8_t* at = Argument(tag, 8);
  if (at == nullptr) return 0;
  Put64(at, value);
  return static_cast<size_t>(at - buffer_.data());
}

size_t Writer::AddText(char tag, std::string_view value) {
  if (!Expect(tag)) return 0;
  const size_t at = size_;
  WriteString(value);
  return overflowed_ ? 0 : at;
}

size_t Writer::AddInt(int32_t value) { return Add32('i', static_cast<uint32_t>(value)); }
size_t Writer::AddFloat(float value) { return Add32('f', std::bit_cast<uint32_t>(value)); }
size_t Writer::AddString(std::string_view value) { return AddText('s', value); }
size_t Writer::AddInt64(int64_t value) { return Add64('h', static_cast<uint64_t>(value)); }
size_t Writer::AddTimeTag(TimeTag value) { return Add64('t', value); }
size_t Writer::AddDouble(double value) { return Add64('d', std::bit_cast<uint64_t>(value)); }
size_t Writer::AddSymbol(std::string_view value) { return AddText('S', value); }
size_t Writer::AddChar(char value) { return Add32('c', static_cast<uint8_t>(value)); }
size_t Writer::AddRgba(uint32_t value) { return Add32('r', value); }
size_t Writer::AddMidi(uint32_t value) { return Add32('m', value); }

size_t Writer::AddBlob(std::span<const uint8_t> value) {
  uint8_t* at = Argument('b', BlobSize(value.size()));
  if (at == nullptr) return 0;
  Put32(at, static_cast<uint32_t>(value.size()));
  if (!value.empty()) std::memcpy(at + 4, value.data(), value.size());
  std::memset(at + 4 + value.size(), 0, BlobSize(value.size()) - 4 - value.size());
  return static_cast<size_t>(at - buffer_.data());
}

bool LooksLikeOsc(std::span<const uint8_t> d) {
  return !d.empty() && (d[0] == '/' || (d.size() >= 8 && std::memcmp(d.data(), "#bundle", 8) == 0));
}

}  // namespace animera::osc
