// SPDX-License-Identifier: MIT
//
// The Xsens MVN decoder's drops (xsens_harness.h): each kind of bad datagram dropped with its reason, and a
// sample split over several datagrams put back together.
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "xsens_harness.h"

namespace animera {
namespace {

using namespace xsens_harness;

// A quaternion pose of the 23 body segments, every one at identity at the origin but the Pelvis, at `pelvis`.
Bytes BodyPose(HeaderFields h, Vec3 pelvis = Vec3(0.0f, 0.0f, 0.9f)) {
  Writer w;
  for (int id = 1; id <= 23; ++id) w.Item(id, id == 1 ? pelvis : Vec3(0.0f, 0.0f, 0.1f * static_cast<float>(id)), 1, 0, 0, 0);
  h.items = 23;
  return Mxtp(h, w.b);
}

TEST(Xsens, EachKindOfBadDatagramIsDroppedWithItsReason) {
  Emulated mvn;
  const std::vector<Bytes> described = mvn.Describe();
  const Bytes pose = mvn.Whole(0, SomeRotations(23));
  EXPECT_EQ(OnlyDrop({}, {}), DropReason::kEmpty);
  {
    xsens::Decoder decoder;
    RecordingSink sink;
    Bytes big = pose;
    Datagram d{big, net::Endpoint::LoopbackV4(50000), 1, true, 0};
    decoder.Decode(d, sink);
    EXPECT_EQ(sink.dropped(DropReason::kTooLarge), 1u);
  }
  EXPECT_EQ(OnlyDrop({}, {'/', 'V', 'M', 'C', 0, 0, 0, 0}), DropReason::kXsensNotXsens);
  Bytes not_hex = pose;
  not_hex[5] = 'G';
  EXPECT_EQ(OnlyDrop({}, not_hex), DropReason::kXsensNotXsens);
  // Cut anywhere: shorter than its header, or than its payload size says.
  for (size_t cut : {size_t{3}, size_t{10}, size_t{23}, size_t{24}, pose.size() / 2, pose.size() - 1}) {
    EXPECT_EQ(OnlyDrop({}, Bytes(pose.begin(), pose.begin() + static_cast<long>(cut))), DropReason::kXsensTruncated) << cut;
  }
  Bytes longer = pose;
  longer.push_back(0);
  EXPECT_EQ(OnlyDrop({}, longer), DropReason::kXsensTruncated);
  // Items that disagree with the payload (the size field left 0, as older senders do).
  Bytes items = pose;
  items[11] = 22;
  items[22] = items[23] = 0;
  EXPECT_EQ(OnlyDrop({}, items), DropReason::kXsensTruncated);
  // Types the decoder does not use: Euler poses, joint angles, centre of mass, one never defined.
  for (const char* type : {"01", "03", "20", "21", "24", "7F"}) {
    HeaderFields f;
    f.type = type;
    EXPECT_EQ(OnlyDrop({}, Mxtp(f, Bytes(12, 0))), DropReason::kXsensType) << type;
  }
  // Values: a NaN, a quaternion far from unit length.
  Bytes nan = pose;
  const float not_a_number = std::numeric_limits<float>::quiet_NaN();
  uint32_t bits;
  std::memcpy(&bits, &not_a_number, 4);
  for (int b = 0; b < 4; ++b) nan[24 + 32 * 5 + 8 + b] = static_cast<uint8_t>(bits >> (24 - 8 * b));  // Neck's y
  EXPECT_EQ(OnlyDrop(described, nan), DropReason::kNonFinite);
  Writer twice;
  for (int id = 1; id <= 23; ++id) twice.Item(id, Vec3(0.0f), id == 9 ? 2.0f : 1.0f, 0, 0, 0);
  HeaderFields f;
  f.items = 23;
  EXPECT_EQ(OnlyDrop({}, Mxtp(f, twice.b)), DropReason::kNotNormalized);
  // Segments: one twice (and one missing), one beyond the layout, a body of 22, 3 fingers.
  Writer repeated, beyond;
  for (int id = 1; id <= 23; ++id) repeated.Item(id == 23 ? 22 : id, Vec3(0.0f), 1, 0, 0, 0);
  for (int id = 1; id <= 23; ++id) beyond.Item(id == 23 ? 30 : id, Vec3(0.0f), 1, 0, 0, 0);
  EXPECT_EQ(OnlyDrop({}, Mxtp(f, repeated.b)), DropReason::kXsensSegments);
  EXPECT_EQ(OnlyDrop({}, Mxtp(f, beyond.b)), DropReason::kXsensSegments);
  HeaderFields odd = f;
  odd.body = 22;
  EXPECT_EQ(OnlyDrop({}, BodyPose(odd)), DropReason::kXsensSegments);
  odd = f;
  odd.fingers = 3;
  EXPECT_EQ(OnlyDrop({}, BodyPose(odd)), DropReason::kXsensSegments);
  // 23 items where the counts say 63.
  HeaderFields gloved = f;
  gloved.fingers = 40;
  EXPECT_EQ(OnlyDrop({}, BodyPose(gloved)), DropReason::kJointCountMismatch);
  // A time code that is not one; a meta data string running past the end; a T-pose without the head.
  HeaderFields tc;
  tc.type = "25";
  Writer code;
  code.Text("12:34:56:789");
  EXPECT_EQ(OnlyDrop({}, Mxtp(tc, code.b)), DropReason::kXsensTimeCode);
  HeaderFields meta;
  meta.type = "12";
  Writer text;
  text.U32(100);
  text.Text("name:x");
  EXPECT_EQ(OnlyDrop({}, Mxtp(meta, text.b)), DropReason::kXsensTruncated);
  HeaderFields scale;
  scale.type = "13";
  Writer headless;
  headless.U32(22);
  for (size_t j = 0; j < 22; ++j) {
    headless.Text(XsensSkeleton()[j == 6 ? 22 : j].name);
    headless.F32(0), headless.F32(0), headless.F32(static_cast<float>(j));
  }
  headless.U32(0);
  EXPECT_EQ(OnlyDrop({}, Mxtp(scale, headless.b)), DropReason::kBadSkeleton);
  Writer doubled;
  doubled.U32(24);
  for (size_t j = 0; j < 24; ++j) {
    doubled.Text(XsensSkeleton()[j % 23].name);
    doubled.F32(0), doubled.F32(0), doubled.F32(static_cast<float>(j));
  }
  doubled.U32(0);
  EXPECT_EQ(OnlyDrop({}, Mxtp(scale, doubled.b)), DropReason::kBadSkeleton);
  // A character the listener is not set to follow.
  xsens::DecoderOptions only_one;
  only_one.character = 1;
  EXPECT_EQ(OnlyDrop({}, pose, only_one), DropReason::kXsensCharacter);
}

TEST(Xsens, ASplitSampleIsPutBackTogether) {
  emulators::XsensStreamOptions split;
  split.segments_per_datagram = 10;
  Emulated whole, parts(XsensSkeleton(), split);
  const std::vector<Quat> rotations = SomeRotations(23);
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, parts.Describe());
  const std::vector<Bytes> sample = parts.Frame(5, rotations, Vec3(0.1f, 0.2f, 0.9f));
  ASSERT_EQ(sample.size(), 3u);  // 10, 10 and 3 segments
  EXPECT_EQ(sample[0][10], 0x00);
  EXPECT_EQ(sample[2][10], 0x82);
  Feed(decoder, sink, sample[0]);
  Feed(decoder, sink, sample[1]);
  EXPECT_TRUE(sink.poses.empty());  // nothing yet
  Feed(decoder, sink, sample[2]);
  ASSERT_EQ(sink.poses.size(), 1u);
  // The same pose as the sample sent whole.
  xsens::Decoder other;
  RecordingSink whole_sink;
  Feed(other, whole_sink, whole.Whole(5, rotations, Vec3(0.1f, 0.2f, 0.9f)));
  EXPECT_EQ(sink.poses[0].rotations, whole_sink.poses.at(0).rotations);
  EXPECT_EQ(sink.poses[0].root, whole_sink.poses[0].root);
  EXPECT_EQ(sink.total_drops(), 0u);

  // A part lost: the sample is given up once the next begins, counted once, and the next decodes.
  const std::vector<Bytes> lost = parts.Frame(6, rotations, Vec3(0.0f));
  Feed(decoder, sink, lost[0]);
  Feed(decoder, sink, lost[2]);  // the last part, out of order: refused, and its sample given up
  EXPECT_EQ(sink.dropped(DropReason::kXsensIncomplete), 2u);
  const std::vector<Bytes> dropped_tail = parts.Frame(7, rotations, Vec3(0.0f));
  Feed(decoder, sink, dropped_tail[0]);
  Feed(decoder, sink, dropped_tail[1]);
  FeedAll(decoder, sink, parts.Frame(8, rotations, Vec3(0.0f)));  // begins before 7 ended: 7 is given up
  EXPECT_EQ(sink.dropped(DropReason::kXsensIncomplete), 3u);
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_EQ(sink.poses[1].sequence, 8u);
  // A part of another sample in the middle of one.
  const std::vector<Bytes> nine = parts.Frame(9, rotations, Vec3(0.0f)), ten = parts.Frame(10, rotations, Vec3(0.0f));
  Feed(decoder, sink, nine[0]);
  Feed(decoder, sink, ten[1]);
  EXPECT_EQ(sink.dropped(DropReason::kXsensIncomplete), 5u);
  EXPECT_EQ(sink.poses.size(), 2u);
  // More parts than any character has segments: refused as segments, bounded.
  HeaderFields f;
  f.counter = 0;
  Writer many;
  for (int id = 1; id <= 23; ++id) many.Item(id, Vec3(0.0f), 1, 0, 0, 0);
  f.items = 23;
  const uint64_t segments_before = sink.dropped(DropReason::kXsensSegments);
  for (uint8_t part = 0; part < 3; ++part) {
    f.counter = part;
    Feed(decoder, sink, Mxtp(f, many.b));
  }
  EXPECT_EQ(sink.dropped(DropReason::kXsensSegments), segments_before + 1);
}

}  // namespace
}  // namespace animera
