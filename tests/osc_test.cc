// SPDX-License-Identifier: MIT
// The OSC 1.0 codec (osc_harness.h): exact bytes against the specification's examples and hand-built
// datagrams, and round trips of every type. (osc_malformed_test.cc has each malformed kind with its
// result, osc_writer_test.cc the writer's overflow, and osc_liblo_test.cc the cross-check with liblo.)
#include "protocols/osc/osc.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "osc_harness.h"

namespace animera::osc {
namespace {

using namespace harness;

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

}  // namespace
}  // namespace animera::osc
