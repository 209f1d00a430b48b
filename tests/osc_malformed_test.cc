// SPDX-License-Identifier: MIT
// The OSC reader's refusals (osc_harness.h): each malformed message and datagram with its result and
// offset, and every result's name and description.
#include <string>
#include <vector>

#include "osc_harness.h"

namespace animera::osc {
namespace {

using namespace harness;
using namespace std::string_literals;

// ---- Malformed datagrams

struct Malformed {
  const char* what;
  std::string bytes;
  ReadResult result;
  size_t offset;
};

void ExpectRejected(const std::string& bytes, ReadResult result, size_t offset) {
  const Decoded d = Decode(Bytes(bytes));
  EXPECT_EQ(d.status.result, result) << ReadResultName(d.status.result) << " at " << d.status.offset;
  EXPECT_EQ(d.status.offset, offset);
  EXPECT_TRUE(d.lines.empty()) << "a malformed datagram delivered " << d.lines.size() << " messages";
}

TEST(OscReader, RejectsEachMalformedMessage) {
  using R = ReadResult;
  const std::vector<Malformed> cases = {
      {"string without terminator", "/osc", R::kTruncated, 0},
      {"no type tags", "/abc\0\0\0\0"s, R::kBadTypeTags, 8},
      {"non-zero padding in the address", "/a\0x,\0\0\0"s, R::kBadPadding, 3},
      {"non-zero padding in the type tags", "/a\0\0,\0\0y"s, R::kBadPadding, 7},
      {"type tags without ','", "/a\0\0f\0\0\0"s + Be32(0), R::kBadTypeTags, 4},
      {"unknown type tag", Msg("/a", "fx", Be32(0) + Be32(0)), R::kBadTypeTags, 6},
      {"array closed before it opens", Msg("/a", "]"), R::kBadTypeTags, 5},
      {"array never closed", Msg("/a", "[i", Be32(1)), R::kBadTypeTags, 4},
      {"int missing", Msg("/a", "i"), R::kTruncated, 8},
      {"int64 cut short", Msg("/a", "h", Be32(1)), R::kTruncated, 8},
      {"string argument without terminator", Msg("/a", "s", "abcd"), R::kTruncated, 8},
      {"string argument with non-zero padding", Msg("/a", "s", "ab\0z"s), R::kBadPadding, 11},
      {"blob longer than the message", Msg("/a", "b", Be32(100) + "abcd"), R::kTruncated, 8},
      {"blob with negative length", Msg("/a", "b", Be32(0xfffffffc) + "abcd"), R::kTruncated, 8},
      {"blob length missing", Msg("/a", "b"), R::kTruncated, 8},
      {"blob with non-zero padding", Msg("/a", "b", Be32(1) + "a\0\0z"s), R::kBadPadding, 15},
      {"bytes after the last argument", Msg("/a", "i", Be32(1) + Be32(2)), R::kTrailingBytes, 12},
      {"neither message nor bundle", "abcd", R::kNotOsc, 0},
  };
  // Each again as the second element of a bundle whose first message is valid: nothing is delivered.
  const std::string good = Msg("/ok", "");
  const size_t shift = kBundleHeaderSize + kElementPrefixSize + good.size() + kElementPrefixSize;
  for (const Malformed& c : cases) {
    SCOPED_TRACE(c.what);
    ExpectRejected(c.bytes, c.result, c.offset);
    ASSERT_EQ(c.bytes.size() % 4, 0u);
    ExpectRejected(Bundle(kImmediately, {good, c.bytes}), c.result, c.offset + shift);
  }
}

TEST(OscReader, RejectsEachMalformedDatagram) {
  using R = ReadResult;
  const std::string good = Msg("/ok", "i", Be32(1));
  const std::string header = "#bundle\0"s + Be64(kImmediately);
  auto nest = [&](size_t depth) {
    std::string packet = good;
    for (size_t i = 0; i < depth; ++i) packet = Bundle(kImmediately, {packet});
    return packet;
  };
  const std::vector<Malformed> cases = {
      {"empty", "", R::kEmpty, 0},
      {"truncated string", "/oscil\0"s, R::kTruncated, 0},
      {"argument cut short", Msg("/a", "f") + "\x43\xdc", R::kTruncated, 8},
      {"bundle header cut short", header.substr(0, 12), R::kTruncated, 0},
      {"bundle-like but not \"#bundle\"", "#bundles" + Be64(1), R::kNotOsc, 0},
      {"element size larger than what remains", header + Be32(100) + good, R::kBadElementSize, 16},
      {"element size not a multiple of 4", header + Be32(6) + good, R::kBadElementSize, 16},
      {"element size zero", header + Be32(0) + good, R::kBadElementSize, 16},
      {"element size negative", header + Be32(static_cast<uint32_t>(-12)) + good, R::kBadElementSize, 16},
      {"element size smaller than its message", header + Be32(8) + good, R::kTruncated, 28},
      {"element size cut short", header + Be32(12) + good + "\0\0"s, R::kTruncated, 32},
      {"element neither message nor bundle", header + Be32(4) + "abcd", R::kNotOsc, 20},
      {"nested too deep", nest(kMaxBundleDepth + 1), R::kTooDeep, kMaxBundleDepth * 20},
  };
  for (const Malformed& c : cases) {
    SCOPED_TRACE(c.what);
    ExpectRejected(c.bytes, c.result, c.offset);
  }
  EXPECT_TRUE(Validate(Bytes(nest(kMaxBundleDepth))).ok());
}

TEST(OscReadResult, EveryResultHasADistinctNameAndADescription) {
  std::vector<std::string_view> names;
  for (size_t i = 0; i < static_cast<size_t>(ReadResult::kCount); ++i) {
    const auto r = static_cast<ReadResult>(i);
    EXPECT_FALSE(ReadResultName(r).empty());
    EXPECT_FALSE(ReadResultDescription(r).empty());
    for (const std::string_view other : names) EXPECT_NE(ReadResultName(r), other);
    names.push_back(ReadResultName(r));
  }
}

}  // namespace
}  // namespace animera::osc
