// SPDX-License-Identifier: MIT
//
// The Axis Neuron decoder's datagrams (axis_harness.h): every kind of bad datagram dropped with its
// reason, and split frames joined, bounded and, when abandoned, counted.
#include <limits>

#include "math/euler.h"
#include "axis_harness.h"

namespace animera {
namespace {

using namespace axis_harness;

// Each kind of unusable datagram, fed after a good frame, is dropped with its reason and nothing else.
TEST(Axis, EachKindOfBadDatagramIsDroppedWithItsReason) {
  Emulated neuron;
  const std::vector<uint8_t> good = neuron.One(5);
  const auto drop = [&](std::vector<uint8_t> bytes) {
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, good);
    EXPECT_EQ(sink.poses.size(), 1u);
    Feed(decoder, sink, std::move(bytes));
    EXPECT_EQ(sink.poses.size(), 1u);
    EXPECT_EQ(sink.announcements.size(), 1u);
    EXPECT_EQ(sink.total_drops(), 1u);
    return OnlyDrop(sink);
  };
  const auto text = [&](const std::string& t) { return drop(std::vector<uint8_t>(t.begin(), t.end())); };
  const float nan = std::numeric_limits<float>::quiet_NaN();

  EXPECT_EQ(drop({}), DropReason::kEmpty);
  EXPECT_EQ(drop({0x00, 0x01, 0x02, 0x03}), DropReason::kAxisNotAxis);
  EXPECT_EQ(text("/VMC/Ext/Bone/Pos ||"), DropReason::kAxisNotAxis);
  // Binary headers: cut short, without the end token, with flags that are not BOOLs or disagree with the count.
  EXPECT_EQ(drop(std::vector<uint8_t>(good.begin(), good.begin() + 40)), DropReason::kAxisHeader);
  std::vector<uint8_t> token = good;
  token[63] = 0x00;
  EXPECT_EQ(drop(token), DropReason::kAxisHeader);
  std::vector<uint8_t> flags = good;
  flags[8] = 2;
  EXPECT_EQ(drop(flags), DropReason::kAxisHeader);
  Header h;
  h.displacement = false;
  std::vector<float> with_displacement(354, 0.0f);
  EXPECT_EQ(drop(Binary(h, with_displacement)), DropReason::kAxisHeader);  // v11 says none, DataCount says 354
  std::vector<uint8_t> version = good;
  version[5] = 2;
  EXPECT_EQ(drop(version), DropReason::kAxisVersion);
  // A count that fits no layout of 59 bones, in either form.
  EXPECT_EQ(drop(Binary(Header{}, std::vector<float>(200, 0.0f))), DropReason::kJointCountMismatch);
  EXPECT_EQ(text(Text(0, "Avatar00", std::vector<float>(179, 0.0f))), DropReason::kJointCountMismatch);
  EXPECT_EQ(text(Text(0, "Avatar00", std::vector<float>(400, 0.0f))), DropReason::kJointCountMismatch);
  // Longer than its header says.
  std::vector<uint8_t> longer = good;
  longer.insert(longer.end(), 4, 0);
  EXPECT_EQ(drop(longer), DropReason::kAxisLength);
  // Non-finite values.
  std::vector<float> values = Rotations(Vec3(0, 90, 0));
  values[40] = nan;
  EXPECT_EQ(drop(Binary(Header{}, values)), DropReason::kNonFinite);
  EXPECT_EQ(text("0 Avatar00 nan" + Text(0, "", std::vector<float>(179, 1.0f)).substr(2)), DropReason::kNonFinite);
  EXPECT_EQ(text("0 Avatar00 1e99" + Text(0, "", std::vector<float>(179, 1.0f)).substr(2)), DropReason::kNonFinite);
  // Malformed text: index, name or value.
  EXPECT_EQ(text("12abc Avatar00" + Text(0, "", std::vector<float>(180, 1.0f)).substr(2)), DropReason::kAxisText);
  EXPECT_EQ(text("0 ||"), DropReason::kAxisText);
  EXPECT_EQ(text("0 Avatar00 1.5 x2.0" + Text(0, "", std::vector<float>(178, 1.0f)).substr(2)), DropReason::kAxisText);
  EXPECT_EQ(text("0 " + std::string(33, 'A') + Text(0, "", std::vector<float>(180, 1.0f)).substr(2)), DropReason::kAxisText);
  {
    // After a terminator, what follows must begin a frame.
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, Text(0, "Avatar00", std::vector<float>(180, 1.0f)) + "garbage");
    EXPECT_EQ(sink.poses.size(), 1u);
    EXPECT_EQ(OnlyDrop(sink), DropReason::kAxisText);
  }

  axis::Decoder decoder;
  RecordingSink sink;
  std::vector<uint8_t> big = good;
  Datagram d{big, net::Endpoint::LoopbackV4(50000), 1, true, 0};
  decoder.Decode(d, sink);
  EXPECT_EQ(OnlyDrop(sink), DropReason::kTooLarge);
}

TEST(Axis, SplitFramesAreJoinedAndBoundedAndAnAbandonedOneIsCounted) {
  emulators::AxisOptions options;
  options.split_at = 1024;
  Emulated neuron(options);
  const std::vector<std::vector<uint8_t>> a = neuron.Frame(1, SomePose(), Vec3(0, 90, 0));
  const std::vector<std::vector<uint8_t>> b = neuron.Frame(2, SomePose(), Vec3(0, 90, 0));
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].size(), 1024u);
  EXPECT_EQ(a[1].size(), 1480u - 1024u);
  {
    // The next frame begins before the rest of the first came: the first is dropped, the second read.
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, a[0]);
    Feed(decoder, sink, b[0]);
    EXPECT_EQ(OnlyDrop(sink), DropReason::kAxisIncomplete);
    Feed(decoder, sink, b[1]);
    ASSERT_EQ(sink.poses.size(), 1u);
    EXPECT_EQ(sink.poses[0].sequence, 2u);
  }
  {
    // A continuation longer than the frame's rest.
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, a[0]);
    std::vector<uint8_t> rest = a[1];
    rest.push_back(0);
    Feed(decoder, sink, rest);
    EXPECT_EQ(OnlyDrop(sink), DropReason::kAxisLength);
    EXPECT_TRUE(sink.poses.empty());
  }
  {
    // Each socket joins its own frames: another port's datagram does not continue this one's.
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, a[0], 50000);
    Feed(decoder, sink, b[0], 50001);
    Feed(decoder, sink, a[1], 50000);
    Feed(decoder, sink, b[1], 50001);
    EXPECT_EQ(sink.total_drops(), 0u);
    EXPECT_EQ(sink.poses.size(), 2u);
  }
  {
    // Text split anywhere, even inside its terminator, and text that never ends is bounded.
    const std::string frame = Text(4, "Avatar04", Rotations(Vec3(0, 90, 0), 3, {10, 20, 30}));
    const size_t cut = frame.find("||") + 1;
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, frame.substr(0, cut));
    EXPECT_TRUE(sink.poses.empty());
    Feed(decoder, sink, frame.substr(cut));
    ASSERT_EQ(sink.poses.size(), 1u);
    EXPECT_EQ(sink.poses[0].stream, "axis:Avatar04");
    const std::array<double, 3> radians{10 * kDegreesToRadians, 20 * kDegreesToRadians, 30 * kDegreesToRadians};
    EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[3], FromGlm(QuatFromEuler(EulerOrder{{1, 0, 2}}, radians)), 1e-6));
    std::string endless = "0 Avatar00";
    while (endless.size() < axis::kMaxPendingBytes) endless += " 1.000000";
    Feed(decoder, sink, endless.substr(0, 9000));
    EXPECT_EQ(sink.total_drops(), 0u);
    Feed(decoder, sink, endless.substr(9000));
    EXPECT_EQ(OnlyDrop(sink), DropReason::kAxisLength);
  }
}

}  // namespace
}  // namespace animera
