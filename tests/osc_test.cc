// SPDX-License-Identifier: MIT
// The OSC 1.0 codec: exact bytes against the specification's examples and hand-built datagrams, round
// trips of every type, each malformed kind with its result, writer overflow, and a cross-check with
// liblo over loopback UDP (tests/osc/liblo_peer.py, run with /usr/bin/python3).
#include "protocols/osc/osc.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "python_peer.h"

#ifndef ANIMERA_TEST_SOURCE_DIR
#error "define ANIMERA_TEST_SOURCE_DIR as the tests directory (it holds osc/liblo_peer.py)"
#endif

extern char** environ;

namespace animera::osc {
namespace {

using namespace std::string_literals;
using Clock = std::chrono::steady_clock;

// ---- Hand-built datagrams: an oracle that shares no code with the writer

std::string Be32(uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8), static_cast<char>(v)};
}
std::string Be64(uint64_t v) { return Be32(static_cast<uint32_t>(v >> 32)) + Be32(static_cast<uint32_t>(v)); }
std::string Str(const std::string& s) { return s + std::string(4 - s.size() % 4, '\0'); }
std::string Msg(const std::string& address, const std::string& tags, const std::string& arguments = "") {
  return Str(address) + Str("," + tags) + arguments;
}
std::string Bundle(TimeTag time_tag, const std::vector<std::string>& elements) {
  std::string out = "#bundle\0"s + Be64(time_tag);
  for (const std::string& e : elements) out += Be32(static_cast<uint32_t>(e.size())) + e;
  return out;
}
std::span<const uint8_t> Bytes(const std::string& s) { return {reinterpret_cast<const uint8_t*>(s.data()), s.size()}; }
std::string Text(std::span<const uint8_t> bytes) { return {reinterpret_cast<const char*>(bytes.data()), bytes.size()}; }

constexpr TimeTag Seconds(uint32_t whole, uint32_t fraction = 0) { return TimeTag{whole} << 32 | fraction; }

// ---- Messages rendered as one line, in the format liblo_peer.py prints

std::string Format(const char* format, double v) {
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

std::string Quote(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string Render(const Message& m, Arguments a) {
  std::string out = "{\"time\":" + std::to_string(m.time_tag) + ",\"address\":" + Quote(m.address) +
                    ",\"types\":" + Quote(m.type_tags) + ",\"args\":[";
  auto add = [&](const std::string& item) {
    if (out.back() != '[') out += ',';
    out += item;
  };
  while (a.remaining() > 0) {
    int32_t i = 0;
    float f = 0;
    std::string_view s;
    std::span<const uint8_t> blob;
    int64_t h = 0;
    uint64_t t = 0;
    double d = 0;
    char c = 0;
    uint32_t u = 0;
    bool b = false;
    if (a.NextInt(i)) add(std::to_string(i));
    else if (a.NextFloat(f)) add(Format("%.9g", f));
    else if (a.NextString(s) || a.NextSymbol(s)) add(Quote(s));
    else if (a.NextInt64(h)) add(std::to_string(h));
    else if (a.NextTimeTag(t)) add(std::to_string(t));
    else if (a.NextDouble(d)) add(Format("%.17g", d));
    else if (a.NextChar(c)) add(Quote(std::string(1, c)));
    else if (a.NextRgba(u)) add(std::to_string(u));
    else if (a.NextBool(b)) add(b ? "true" : "false");
    else if (a.NextNil()) add("null");
    else if (a.NextInfinitum()) add("\"inf\"");
    else if (a.NextArrayBegin()) add("[");
    else if (a.NextArrayEnd()) out += ']';
    else if (a.NextMidi(u)) {
      add("[" + std::to_string(u >> 24) + "," + std::to_string(u >> 16 & 0xff) + "," + std::to_string(u >> 8 & 0xff) +
          "," + std::to_string(u & 0xff) + "]");
    } else if (a.NextBlob(blob)) {
      add("[");
      for (const uint8_t byte : blob) add(std::to_string(byte));
      out += ']';
    } else {
      ADD_FAILURE() << "no accessor read tag '" << a.next_tag() << "'";
      a.Skip();
    }
  }
  return out + "]}";
}

struct Decoded {
  ReadStatus status;
  std::vector<std::string> lines;  // one per delivered message
};

Decoded Decode(std::span<const uint8_t> datagram) {
  Decoded out;
  out.status = Read(datagram, [&](const Message& m, Arguments a) { out.lines.push_back(Render(m, a)); });
  return out;
}

std::string Line(TimeTag time, const std::string& address, const std::string& types, const std::string& args) {
  return "{\"time\":" + std::to_string(time) + ",\"address\":\"" + address + "\",\"types\":\"" + types +
         "\",\"args\":[" + args + "]}";
}

// ---- Exact bytes

TEST(OscWriter, MatchesSpecificationExample) {
  // OSC 1.0 specification, "Examples": the message "/oscillator/4/frequency" ",f" 440.0.
  const std::vector<uint8_t> spec = {0x2f, 0x6f, 0x73, 0x63, 0x69, 0x6c, 0x6c, 0x61, 0x74, 0x6f, 0x72, 0x2f,
                                     0x34, 0x2f, 0x66, 0x72, 0x65, 0x71, 0x75, 0x65, 0x6e, 0x63, 0x79, 0x00,
                                     0x2c, 0x66, 0x00, 0x00, 0x43, 0xdc, 0x00, 0x00};
  uint8_t buffer[64];
  Writer w(buffer);
  w.BeginMessage("/oscillator/4/frequency", "f");
  EXPECT_EQ(w.AddFloat(440.0f), 28u);
  w.EndMessage();
  ASSERT_FALSE(w.overflowed());
  EXPECT_EQ(std::vector<uint8_t>(w.bytes().begin(), w.bytes().end()), spec);

  const Decoded d = Decode(spec);
  EXPECT_TRUE(d.status.ok());
  EXPECT_EQ(d.lines, std::vector{Line(kImmediately, "/oscillator/4/frequency", "f", "440")});
}

TEST(OscWriter, MatchesSpecificationSecondExample) {
  // The same section: "/foo" ",iisff" 1000 -1 "hello" 1.234 5.678.
  const std::vector<uint8_t> spec = {0x2f, 0x66, 0x6f, 0x6f, 0x00, 0x00, 0x00, 0x00, 0x2c, 0x69, 0x69, 0x73,
                                     0x66, 0x66, 0x00, 0x00, 0x00, 0x00, 0x03, 0xe8, 0xff, 0xff, 0xff, 0xff,
                                     0x68, 0x65, 0x6c, 0x6c, 0x6f, 0x00, 0x00, 0x00, 0x3f, 0x9d, 0xf3, 0xb6,
                                     0x40, 0xb5, 0xb2, 0x2d};
  uint8_t buffer[64];
  Writer w(buffer);
  w.BeginMessage("/foo", "iisff");
  w.AddInt(1000);
  w.AddInt(-1);
  w.AddString("hello");
  w.AddFloat(1.234f);
  w.AddFloat(5.678f);
  w.EndMessage();
  EXPECT_EQ(std::vector<uint8_t>(w.bytes().begin(), w.bytes().end()), spec);
  EXPECT_EQ(Decode(spec).lines,
            std::vector{Line(kImmediately, "/foo", "iisff", "1000,-1,\"hello\",1.23399997,5.67799997")});
}

TEST(OscWriter, NestedBundlesMatchHandBuiltBytes) {
  std::vector<uint8_t> buffer(256);
  Writer w(buffer);
  w.BeginBundle(Seconds(100, 0x80000000));
  w.BeginMessage("/a", "s");
  w.AddString("hello");
  w.EndMessage();
  w.BeginBundle(Seconds(200));
  w.BeginMessage("/b", "f");
  w.AddFloat(3.5f);
  w.EndMessage();
  w.EndBundle();
  w.BeginMessage("/c", "");
  w.EndMessage();
  w.EndBundle();
  ASSERT_FALSE(w.overflowed());
  const std::string expected =
      Bundle(Seconds(100, 0x80000000), {Msg("/a", "s", Str("hello")),
                                        Bundle(Seconds(200), {Msg("/b", "f", Be32(0x40600000))}), Msg("/c", "")});
  EXPECT_EQ(Text(w.bytes()), expected);
  EXPECT_EQ(Decode(w.bytes()).lines, (std::vector{Line(Seconds(100, 0x80000000), "/a", "s", "\"hello\""),
                                                  Line(Seconds(200), "/b", "f", "3.5"),
                                                  Line(Seconds(100, 0x80000000), "/c", "", "")}));
}

// ---- Round trips

TEST(OscRoundTrip, EveryType) {
  const uint8_t blob[] = {0xde, 0xad, 0xbe, 0xef, 0x01};
  std::vector<uint8_t> buffer(512);
  Writer w(buffer);
  w.BeginMessage("/every", "ifsbhtdScrmTFNI[if]");
  w.AddInt(std::numeric_limits<int32_t>::min());
  w.AddFloat(1.5f);
  w.AddString("");
  w.AddBlob(blob);
  w.AddInt64(std::numeric_limits<int64_t>::min());
  w.AddTimeTag(0x0123456789abcdef);
  w.AddDouble(-1234.5);
  w.AddSymbol("abc");
  w.AddChar('z');
  w.AddRgba(0x11223344);
  w.AddMidi(0x0190407f);
  w.AddInt(3);
  w.AddFloat(0.25f);
  w.EndMessage();
  ASSERT_FALSE(w.overflowed());
  EXPECT_EQ(w.size(), MessageSize("/every", "ifsbhtdScrmTFNI[if]", StringSize("") + BlobSize(5) + StringSize("abc")));
  const Decoded d = Decode(w.bytes());
  ASSERT_TRUE(d.status.ok()) << ReadResultName(d.status.result) << " at " << d.status.offset;
  EXPECT_EQ(d.lines, std::vector{Line(kImmediately, "/every", "ifsbhtdScrmTFNI[if]",
                                      "-2147483648,1.5,\"\",[222,173,190,239,1],-9223372036854775808,"
                                      "81985529216486895,-1234.5,\"abc\",\"z\",287454020,[1,144,64,127],"
                                      "true,false,null,\"inf\",[3,0.25]")});
}

TEST(OscRoundTrip, StringsAndBlobsOfEveryPaddingLength) {
  for (size_t n = 0; n < 10; ++n) {
    const std::string s(n, 'x');
    const std::vector<uint8_t> blob(n, 0x7f);
    std::vector<uint8_t> buffer(128);
    Writer w(buffer);
    w.BeginMessage("/p", "sb");
    const size_t string_at = w.AddString(s);
    const size_t blob_at = w.AddBlob(blob);
    w.EndMessage();
    EXPECT_EQ(blob_at - string_at, StringSize(s));
    EXPECT_EQ(w.size() - blob_at, BlobSize(n));
    Read(w.bytes(), [&](const Message&, Arguments a) {
      std::string_view got_s;
      std::span<const uint8_t> got_blob;
      EXPECT_TRUE(a.NextString(got_s));
      EXPECT_TRUE(a.NextBlob(got_blob));
      EXPECT_EQ(got_s, s);
      EXPECT_EQ(std::vector<uint8_t>(got_blob.begin(), got_blob.end()), blob);
    });
  }
}

TEST(OscReader, WrongAccessorReturnsFalseAndStaysPut) {
  const std::string m = Msg("/m", "fi", Be32(0x3f800000) + Be32(7));
  Read(Bytes(m), [](const Message&, Arguments a) {
    int32_t i = 0;
    std::string_view s;
    EXPECT_EQ(a.remaining(), 2u);
    EXPECT_FALSE(a.NextInt(i));
    EXPECT_FALSE(a.NextString(s));
    float f = 0;
    EXPECT_TRUE(a.NextFloat(f));
    EXPECT_EQ(f, 1.0f);
    EXPECT_FALSE(a.NextFloat(f));
    EXPECT_TRUE(a.NextInt(i));
    EXPECT_EQ(i, 7);
    EXPECT_EQ(a.remaining(), 0u);
    EXPECT_FALSE(a.NextInt(i));
    EXPECT_FALSE(a.Skip());
  });
}

TEST(OscReader, DeliversNaNUnchanged) {
  const std::string m = Msg("/nan", "f", Be32(0x7fc00001));
  int calls = 0;
  EXPECT_TRUE(Read(Bytes(m), [&](const Message&, Arguments a) {
                float f = 0;
                EXPECT_TRUE(a.NextFloat(f));
                EXPECT_TRUE(std::isnan(f));
                ++calls;
              }).ok());
  EXPECT_EQ(calls, 1);
}

TEST(OscReader, AcceptsEmptyBundleAndMessageWithoutArguments) {
  EXPECT_TRUE(Validate(Bytes(Bundle(kImmediately, {}))).ok());
  EXPECT_EQ(Decode(Bytes(Msg("/", ""))).lines, std::vector{Line(kImmediately, "/", "", "")});
}

TEST(OscReader, AcceptsNestingUpToTheLimit) {
  std::vector<uint8_t> buffer(512);
  Writer w(buffer);
  for (uint32_t depth = 1; depth <= kMaxBundleDepth; ++depth) w.BeginBundle(Seconds(depth));
  w.BeginMessage("/deep", "i");
  w.AddInt(8);
  w.EndMessage();
  for (size_t depth = 0; depth < kMaxBundleDepth; ++depth) w.EndBundle();
  ASSERT_FALSE(w.overflowed());
  EXPECT_EQ(Decode(w.bytes()).lines, std::vector{Line(Seconds(kMaxBundleDepth), "/deep", "i", "8")});
}

TEST(OscReader, AcceptsMessagesUpToTheLimit) {
  std::vector<uint8_t> buffer(kBundleHeaderSize + (kMaxMessages + 1) * (kElementPrefixSize + MessageSize("/", "")));
  for (const size_t count : {kMaxMessages, kMaxMessages + 1}) {
    Writer w(buffer);
    w.BeginBundle();
    for (size_t i = 0; i < count; ++i) {
      w.BeginMessage("/", "");
      w.EndMessage();
    }
    w.EndBundle();
    ASSERT_FALSE(w.overflowed());
    size_t delivered = 0;
    const ReadStatus status = Read(w.bytes(), [&](const Message&, Arguments) { ++delivered; });
    if (count == kMaxMessages) {
      EXPECT_TRUE(status.ok());
      EXPECT_EQ(delivered, count);
    } else {
      EXPECT_EQ(status.result, ReadResult::kTooManyMessages);
      EXPECT_EQ(status.offset, kBundleHeaderSize + kMaxMessages * 12 + kElementPrefixSize);
      EXPECT_EQ(delivered, 0u);
    }
  }
}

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

// ---- Writer

// One datagram using every kind of call, written into a buffer of any size.
void WriteSample(Writer& w) {
  const uint8_t blob[] = {1, 2, 3, 4, 5, 6};
  w.BeginBundle(Seconds(5));
  w.BeginMessage("/VMC/Ext/Bone/Pos", "sfffffff");
  w.AddString("LeftUpperArm");
  for (int i = 0; i < 7; ++i) w.AddFloat(static_cast<float>(i) * 0.5f);
  w.EndMessage();
  w.BeginBundle(Seconds(6));
  w.BeginMessage("/blob", "bhT");
  w.AddBlob(blob);
  w.AddInt64(-5);
  w.EndMessage();
  w.EndBundle();
  w.EndBundle();
}

TEST(OscWriter, OverflowNeverWritesPastTheEnd) {
  std::vector<uint8_t> reference(256);
  Writer full(reference);
  WriteSample(full);
  ASSERT_FALSE(full.overflowed());
  ASSERT_TRUE(Validate(full.bytes()).ok());
  constexpr size_t kCanary = 16;
  for (size_t n = 0; n <= full.size(); ++n) {
    SCOPED_TRACE(n);
    std::vector<uint8_t> storage(n + kCanary, 0xa5);
    Writer w{std::span(storage).first(n)};
    WriteSample(w);
    EXPECT_EQ(w.overflowed(), n < full.size());
    EXPECT_LE(w.size(), n);
    for (size_t i = n; i < storage.size(); ++i) ASSERT_EQ(storage[i], 0xa5) << "byte " << i << " past the end";
    if (w.overflowed()) {
      EXPECT_EQ(w.AddFloat(1.0f), 0u);  // a no-op once overflowed
    } else {
      EXPECT_EQ(Text(w.bytes()), Text(full.bytes()));
    }
  }
}

TEST(OscWriter, ClearStartsANewDatagram) {
  std::vector<uint8_t> buffer(256);
  Writer w{std::span(buffer).first(8)};
  WriteSample(w);
  ASSERT_TRUE(w.overflowed());
  w = Writer(buffer);
  WriteSample(w);
  const std::string first = Text(w.bytes());
  w.Clear();
  EXPECT_EQ(w.size(), 0u);
  WriteSample(w);
  EXPECT_FALSE(w.overflowed());
  EXPECT_EQ(Text(w.bytes()), first);
}

TEST(OscWriter, RewritesFloatsInPlace) {
  std::vector<uint8_t> buffer(256);
  Writer w(buffer);
  w.BeginBundle();
  w.BeginMessage("/VMC/Ext/Bone/Pos", "sfffffff");
  w.AddString("Hips");
  size_t at[7];
  for (size_t& offset : at) offset = w.AddFloat(0.0f);
  w.EndMessage();
  w.EndBundle();
  ASSERT_FALSE(w.overflowed());
  for (int frame = 1; frame <= 3; ++frame) {
    for (size_t i = 0; i < 7; ++i) {
      Writer::PutFloat(buffer.data() + at[i], static_cast<float>(frame * 10 + static_cast<int>(i)));
    }
    const std::string f = std::to_string(frame);
    EXPECT_EQ(Decode(w.bytes()).lines, std::vector{Line(kImmediately, "/VMC/Ext/Bone/Pos", "sfffffff",
                                                        "\"Hips\"," + f + "0," + f + "1," + f + "2," + f + "3," + f +
                                                            "4," + f + "5," + f + "6")});
  }
}

TEST(OscWriter, MisuseIsCaught) {
  uint8_t buffer[64];
  Writer w(buffer);
  w.BeginMessage("/a", "f");
  // An int where the type tags promise a float: asserted in debug builds, an unusable datagram otherwise.
  EXPECT_DEBUG_DEATH(w.AddInt(1), "misuse");
#ifdef NDEBUG
  EXPECT_TRUE(w.overflowed());
#endif
}

TEST(OscWriter, SplitsBonesIntoBundlesOfAtMost1200Bytes) {
  // The VMC sender's use of MessageSize: start a new bundle before one would pass 1200 bytes.
  constexpr size_t kLimit = 1200;
  std::vector<std::string> names;
  for (size_t i = 0; i < 150; ++i) names.push_back("Bone" + std::string(i % 13, 'x') + std::to_string(i));
  std::vector<std::vector<uint8_t>> datagrams;
  std::vector<uint8_t> buffer(kLimit);
  Writer w(buffer);
  size_t used = 0;
  auto flush = [&] {
    w.EndBundle();
    ASSERT_FALSE(w.overflowed());
    datagrams.emplace_back(w.bytes().begin(), w.bytes().end());
    w.Clear();
  };
  for (const std::string& name : names) {
    const size_t element = kElementPrefixSize + MessageSize("/VMC/Ext/Bone/Pos", "sfffffff", StringSize(name));
    if (used != 0 && used + element > kLimit) flush();
    if (w.size() == 0) {
      w.BeginBundle();
      used = kBundleHeaderSize;
    }
    w.BeginMessage("/VMC/Ext/Bone/Pos", "sfffffff");
    w.AddString(name);
    for (int i = 0; i < 7; ++i) w.AddFloat(0.0f);
    w.EndMessage();
    used += element;
    ASSERT_EQ(w.size(), used);
  }
  flush();
  std::vector<std::string> read;
  for (const std::vector<uint8_t>& d : datagrams) {
    EXPECT_LE(d.size(), kLimit);
    EXPECT_TRUE(Read(d, [&](const Message&, Arguments a) {
                  std::string_view name;
                  EXPECT_TRUE(a.NextString(name));
                  read.emplace_back(name);
                }).ok());
  }
  EXPECT_GT(datagrams.size(), 1u);
  EXPECT_EQ(read, names);
}

// ---- Cross-check with liblo

const std::string kPeerScript = ANIMERA_TEST_SOURCE_DIR "/osc/liblo_peer.py";
constexpr auto kPeerTimeout = std::chrono::seconds(5);

class LoopbackSocket {
 public:
  LoopbackSocket() : fd_(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0)) {
    const sockaddr_in local = Address(0);
    bound_ = fd_ >= 0 && ::bind(fd_, reinterpret_cast<const sockaddr*>(&local), sizeof local) == 0;
  }
  ~LoopbackSocket() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool bound() const { return bound_; }

  uint16_t port() const {
    sockaddr_in local{};
    socklen_t size = sizeof local;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&local), &size);
    return ntohs(local.sin_port);
  }

  bool SendTo(uint16_t port, std::span<const uint8_t> bytes) const {
    const sockaddr_in to = Address(port);
    return ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to) ==
           static_cast<ssize_t>(bytes.size());
  }

  std::optional<std::vector<uint8_t>> Receive(Clock::time_point deadline) const {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    pollfd p{fd_, POLLIN, 0};
    if (left <= 0 || ::poll(&p, 1, static_cast<int>(left)) <= 0) return std::nullopt;
    std::vector<uint8_t> bytes(65536);
    const ssize_t n = ::recv(fd_, bytes.data(), bytes.size(), 0);
    if (n < 0) return std::nullopt;
    bytes.resize(static_cast<size_t>(n));
    return bytes;
  }

 private:
  static sockaddr_in Address(uint16_t port) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return a;
  }

  int fd_;
  bool bound_ = false;
};


TEST(OscLiblo, LibloDecodesOurWriter) {
  ASSERT_TRUE(test::PythonPeerAvailable(kPeerScript));
  test::PythonPeer peer(kPeerScript, {"receive"});
  ASSERT_TRUE(peer.started()) << "cannot run " << test::kSystemPython << ": " << peer.error();
  const auto deadline = Clock::now() + kPeerTimeout;
  const std::optional<std::string> hello = peer.ReadLine(deadline);
  ASSERT_TRUE(hello.has_value()) << "the liblo peer printed nothing in time (its stderr is above)";
  unsigned port = 0;
  ASSERT_EQ(std::sscanf(hello->c_str(), "{\"port\":%u}", &port), 1) << "the liblo peer said: " << *hello;

  std::vector<std::vector<uint8_t>> datagrams;
  auto write = [&](auto&& build) {
    std::vector<uint8_t> buffer(1200);
    Writer w(buffer);
    build(w);
    ASSERT_FALSE(w.overflowed());
    datagrams.emplace_back(w.bytes().begin(), w.bytes().end());
  };
  write([](Writer& w) {
    w.BeginMessage("/VMC/Ext/Bone/Pos", "sfffffff");
    w.AddString("Hips");
    for (const float f : {0.5f, -1.25f, 2.0f, 0.0f, 0.0f, -0.5f, 1.0f}) w.AddFloat(f);
    w.EndMessage();
  });
  write([](Writer& w) {
    const uint8_t blob[] = {1, 2, 3};
    w.BeginMessage("/all", "ifsbhtdScTFNIm");
    w.AddInt(-7);
    w.AddFloat(3.5f);
    w.AddString("text");
    w.AddBlob(blob);
    w.AddInt64((int64_t{1} << 40) + 5);
    w.AddTimeTag(Seconds(7, 0x40000000));
    w.AddDouble(0.1);
    w.AddSymbol("sym");
    w.AddChar('A');
    w.AddMidi(0x01903c7f);
    w.EndMessage();
  });
  write([](Writer& w) {
    w.BeginBundle(Seconds(100, 0x80000000));
    w.BeginMessage("/a", "s");
    w.AddString("hello");
    w.EndMessage();
    w.BeginBundle(Seconds(200, 0x40000000));
    w.BeginMessage("/b", "f");
    w.AddFloat(3.5f);
    w.EndMessage();
    w.BeginMessage("/c", "i");
    w.AddInt(42);
    w.EndMessage();
    w.EndBundle();
    w.BeginMessage("/d", "d");
    w.AddDouble(0.125);
    w.EndMessage();
    w.EndBundle();
  });
  write([](Writer& w) {
    w.BeginMessage("/end", "");
    w.EndMessage();
  });
  LoopbackSocket socket;
  ASSERT_TRUE(socket.bound());
  for (const std::vector<uint8_t>& d : datagrams) ASSERT_TRUE(socket.SendTo(static_cast<uint16_t>(port), d));

  std::vector<std::string> lines;
  while (std::optional<std::string> line = peer.ReadLine(deadline)) lines.push_back(*line);
  auto message = [](const std::string& address, const std::string& types, const std::string& args) {
    return "{\"address\":\"" + address + "\",\"types\":\"" + types + "\",\"args\":[" + args + "]}";
  };
  auto begin = [](TimeTag t) { return "{\"bundle\":\"begin\",\"time\":" + std::to_string(t) + "}"; };
  const std::string end = "{\"bundle\":\"end\"}";
  EXPECT_EQ(lines, (std::vector<std::string>{
                       message("/VMC/Ext/Bone/Pos", "sfffffff", "\"Hips\",0.5,-1.25,2,0,0,-0.5,1"),
                       message("/all", "ifsbhtdScTFNIm",
                               "-7,3.5,\"text\",[1,2,3],1099511627781,31138512896,0.10000000000000001,\"sym\","
                               "\"A\",true,false,null,\"inf\",[1,144,60,127]"),
                       begin(Seconds(100, 0x80000000)),
                       message("/a", "s", "\"hello\""),
                       begin(Seconds(200, 0x40000000)),
                       message("/b", "f", "3.5"),
                       message("/c", "i", "42"),
                       end,
                       message("/d", "d", "0.125"),
                       end,
                       message("/end", "", ""),
                   }));
}

TEST(OscLiblo, ReaderDecodesLiblo) {
  ASSERT_TRUE(test::PythonPeerAvailable(kPeerScript));
  LoopbackSocket socket;
  ASSERT_TRUE(socket.bound());
  test::PythonPeer peer(kPeerScript, {"send", std::to_string(socket.port())});
  ASSERT_TRUE(peer.started()) << "cannot run " << test::kSystemPython << ": " << peer.error();
  const auto deadline = Clock::now() + kPeerTimeout;
  const std::optional<std::string> done = peer.ReadLine(deadline);
  ASSERT_TRUE(done.has_value()) << "the liblo peer printed nothing in time (its stderr is above)";
  unsigned sent = 0;
  ASSERT_EQ(std::sscanf(done->c_str(), "{\"sent\":%u}", &sent), 1) << "the liblo peer said: " << *done;

  std::vector<std::string> lines;
  for (unsigned i = 0; i < sent; ++i) {
    const std::optional<std::vector<uint8_t>> datagram = socket.Receive(deadline);
    ASSERT_TRUE(datagram.has_value()) << "received " << i << " of " << sent << " datagrams";
    const Decoded d = Decode(*datagram);
    EXPECT_TRUE(d.status.ok()) << "datagram " << i << ": " << ReadResultDescription(d.status.result) << " at "
                               << d.status.offset;
    lines.insert(lines.end(), d.lines.begin(), d.lines.end());
  }
  EXPECT_EQ(lines, (std::vector<std::string>{
                       Line(kImmediately, "/VMC/Ext/Bone/Pos", "sfffffff", "\"Hips\",0.5,-1.25,2,0,0,-0.5,1"),
                       Line(kImmediately, "/all", "ifsbhtdScTFNIm",
                            "-7,3.5,\"text\",[1,2,3],1099511627781,31138512896,0.10000000000000001,\"sym\","
                            "\"A\",true,false,null,\"inf\",[1,144,60,127]"),
                       Line(Seconds(100, 0x80000000), "/x", "i", "1"),
                       Line(Seconds(100, 0x80000000), "/y", "s", "\"two\""),
                       Line(0, "/z", "f", "3"),  // pyliblo's Bundle() default time tag
                   }));
}

}  // namespace
}  // namespace animera::osc
