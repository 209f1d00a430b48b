// SPDX-License-Identifier: MIT
// The OSC writer (osc_harness.h): overflow never writes past the end, a cleared writer starts a new
// datagram, floats rewritten in place, misuse caught, and bones split into bundles of at most 1200 bytes.
#include <string>
#include <vector>

#include "osc_harness.h"

namespace animera::osc {
namespace {

using namespace harness;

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

}  // namespace
}  // namespace animera::osc
