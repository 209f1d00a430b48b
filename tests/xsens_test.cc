// SPDX-License-Identifier: MIT
//
// The Xsens MVN decoder: hand-built datagrams and our emulator's, every drop reason, split samples,
// restarts, several characters, fingers, props and objects, units, Unity poses, and the listener's
// settings. The built-in character is MVN's body model.
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "emulators/xsens.h"
#include "math/axes.h"
#include "protocols/registry/listeners.h"
#include "protocols/xsens/decoder.h"
#include "recording_sink.h"
#include "rig/xsens_skeleton.h"
#include "test_support.h"

namespace animera {
namespace {

using test::RecordingSink;
using Bytes = std::vector<uint8_t>;

// Big-endian bytes written by hand, as the specification lays them out.
struct Writer {
  Bytes b;
  void U8(uint8_t v) { b.push_back(v); }
  void U16(uint16_t v) { U8(static_cast<uint8_t>(v >> 8)), U8(static_cast<uint8_t>(v)); }
  void U32(uint32_t v) { U16(static_cast<uint16_t>(v >> 16)), U16(static_cast<uint16_t>(v)); }
  void F32(float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    U32(u);
  }
  void Text(std::string_view s) {
    U32(static_cast<uint32_t>(s.size()));
    b.insert(b.end(), s.begin(), s.end());
  }
  // A pose item: id, position, quaternion given as w, x, y, z.
  void Item(int32_t id, Vec3 p, float w, float x, float y, float z) {
    U32(static_cast<uint32_t>(id));
    F32(p.x), F32(p.y), F32(p.z), F32(w), F32(x), F32(y), F32(z);
  }
};

struct HeaderFields {
  std::string type = "02";
  uint32_t sample = 1;
  uint8_t counter = 0x80;
  uint8_t items = 0;
  uint32_t time_ms = 0;
  uint8_t character = 0;
  uint8_t body = 23, props = 0, fingers = 0;
};

Bytes Mxtp(const HeaderFields& h, const Bytes& payload) {
  Writer w;
  for (char c : std::string("MXTP") + h.type) w.U8(static_cast<uint8_t>(c));
  w.U32(h.sample);
  w.U8(h.counter);
  w.U8(h.items);
  w.U32(h.time_ms);
  w.U8(h.character);
  w.U8(h.body), w.U8(h.props), w.U8(h.fingers);
  w.U16(0);
  w.U16(static_cast<uint16_t>(payload.size()));
  w.b.insert(w.b.end(), payload.begin(), payload.end());
  return w.b;
}

// A quaternion pose of the 23 body segments, every one at identity at the origin but the Pelvis, at `pelvis`.
Bytes BodyPose(HeaderFields h, Vec3 pelvis = Vec3(0.0f, 0.0f, 0.9f)) {
  Writer w;
  for (int id = 1; id <= 23; ++id) w.Item(id, id == 1 ? pelvis : Vec3(0.0f, 0.0f, 0.1f * static_cast<float>(id)), 1, 0, 0, 0);
  h.items = 23;
  return Mxtp(h, w.b);
}

void Feed(xsens::Decoder& decoder, RecordingSink& sink, Bytes bytes, uint16_t port = 50000, uint64_t now_ns = 1'000'000,
          uint32_t host = 0) {
  net::Endpoint from = net::Endpoint::LoopbackV4(port);
  if (host != 0) from = net::Endpoint::Parse("10.0.0." + std::to_string(host), port).value();
  Datagram d{bytes, from, now_ns, false, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}

// The one reason a fresh decoder drops `bytes` for (after `before`), with nothing else reported.
DropReason OnlyDrop(const std::vector<Bytes>& before, Bytes bytes, xsens::DecoderOptions options = {}) {
  xsens::Decoder decoder(options);
  RecordingSink sink;
  for (const Bytes& b : before) Feed(decoder, sink, b);
  const size_t poses = sink.poses.size(), announced = sink.announcements.size();
  const uint64_t drops = sink.total_drops();
  Feed(decoder, sink, std::move(bytes));
  EXPECT_EQ(sink.poses.size(), poses);
  EXPECT_EQ(sink.announcements.size(), announced);
  EXPECT_EQ(sink.total_drops(), drops + 1);
  for (size_t r = 0; r < sink.drops.size(); ++r) {
    if (sink.drops[r] > 0) return static_cast<DropReason>(r);
  }
  return DropReason::kNone;
}

Quat Normalize(Quat q) { return FromGlm(glm::normalize(ToGlm(q))); }

std::vector<Quat> SomeRotations(size_t n) {
  std::vector<Quat> r(n);
  for (size_t j = 0; j < n; ++j) {
    const float f = static_cast<float>(j);
    r[j] = Normalize(Quat{0.3f * std::sin(f), 0.2f * std::cos(2 * f), -0.1f + 0.01f * f, 1.0f});
  }
  return r;
}

struct Emulated {
  explicit Emulated(const Skeleton& skeleton = XsensSkeleton(), emulators::XsensStreamOptions options = {}, uint32_t id = 0,
                    std::string name = "Performer")
      : emulator(emulators::MakeXsensWith(skeleton, emulators::Actor{std::move(name), id}, options).value()) {}
  std::vector<Bytes> Describe() {
    out.Clear();
    emulator->Describe(out);
    return All();
  }
  std::vector<Bytes> Frame(uint64_t index, const std::vector<Quat>& rotations, Vec3 root, uint64_t time_ns = 0) {
    out.Clear();
    emulator->Encode({rotations, root, index, time_ns == 0 ? index * 16'666'667 : time_ns}, out);
    return All();
  }
  Bytes Whole(uint64_t index, const std::vector<Quat>& rotations, Vec3 root = Vec3(0.0f, 0.0f, 0.932f)) {
    std::vector<Bytes> all = Frame(index, rotations, root);
    EXPECT_EQ(all.size(), 1u);
    return all.at(0);
  }
  std::vector<Bytes> All() const {
    std::vector<Bytes> v;
    for (size_t i = 0; i < out.size(); ++i) v.emplace_back(out[i].begin(), out[i].end());
    return v;
  }
  std::unique_ptr<emulators::Emulator> emulator;
  emulators::Datagrams out;
};

void FeedAll(xsens::Decoder& decoder, RecordingSink& sink, const std::vector<Bytes>& all, uint16_t port = 50000,
             uint64_t now_ns = 1'000'000, uint32_t host = 0) {
  for (const Bytes& b : all) Feed(decoder, sink, b, port, now_ns, host);
}

TEST(Xsens, TheBuiltInCharacterIsMvnsBodyModel) {
  const Skeleton& s = XsensSkeleton();
  ASSERT_EQ(s.size(), 23u);
  EXPECT_EQ(s.name(), "xsens");
  EXPECT_EQ(s.axes(), kXsensAxes);
  const char* names[] = {"Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head", "RightShoulder", "RightUpperArm", "RightForeArm",
                         "RightHand", "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand", "RightUpperLeg",
                         "RightLowerLeg", "RightFoot", "RightToe", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToe"};
  const int parents[] = {-1, 0, 1, 2, 3, 4, 5, 4, 7, 8, 9, 4, 11, 12, 13, 0, 15, 16, 17, 0, 19, 20, 21};
  for (size_t j = 0; j < s.size(); ++j) {
    EXPECT_EQ(s[j].name, names[j]);
    EXPECT_EQ(s[j].parent, parents[j]) << names[j];
    EXPECT_EQ(s[j].rest_rotation, kIdentityQuat) << names[j];
  }
  // Z up, X forward, the left side at +Y: the pelvis origin at 0.932 m, the toe tips on the floor.
  const RestPose rest = ComputeRestPose(s);
  EXPECT_NEAR(rest.world_position[0].z, 0.932, 1e-3);
  EXPECT_GT(rest.world_position[s.Find("LeftHand")].y, 0.7);
  EXPECT_LT(rest.world_position[s.Find("RightHand")].y, -0.7);
  EXPECT_GT(rest.world_position[s.Find("LeftToe")].x, 0.1);
  EXPECT_NEAR(rest.world_position[s.Find("LeftToe")].z + s[s.Find("LeftToe")].end_site->z, 0.0, 1e-9);
  EXPECT_NEAR(rest.world_position[s.Find("Head")].z + s[s.Find("Head")].end_site->z, 1.80, 5e-3);
  // The origins lie on the 1/1024 m grid.
  for (const glm::dvec3& p : rest.world_position) {
    for (int a = 0; a < 3; ++a) EXPECT_EQ(p[a] * 1024, std::round(p[a] * 1024));
  }
  // With gloves: the same body and 40 finger segments, the thumbs' metacarpals on the carpus.
  const Skeleton& gloved = XsensSkeletonWithFingers();
  ASSERT_EQ(gloved.size(), 63u);
  for (size_t j = 0; j < 23; ++j) EXPECT_EQ(gloved[j].offset, s[j].offset);
  EXPECT_EQ(gloved[23].name, "LeftCarpus");
  EXPECT_EQ(gloved[gloved.Find("LeftFirstMC")].parent, gloved.Find("LeftCarpus"));
  EXPECT_EQ(gloved[gloved.Find("RightFifthDP")].parent, gloved.Find("RightFifthMP"));
  EXPECT_EQ(gloved[gloved.Find("RightSecondMC")].parent, gloved.Find("RightHand"));
  EXPECT_GT(ComputeRestPose(gloved).world_position[gloved.Find("LeftThirdDP")].y, 0.9);
}

TEST(Xsens, EmulatedStreamDecodesToTheBuiltInCharacterAndItsRotations) {
  Emulated mvn(XsensSkeleton(), {}, 3);
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, mvn.Describe());
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_FALSE(sink.announcements.empty());
  for (const auto& a : sink.announcements) EXPECT_EQ(a.stream, "xsens:Performer");
  EXPECT_EQ(sink.skeletons.back(), XsensSkeleton());  // bit for bit, end sites included
  const std::vector<Quat> rotations = SomeRotations(23);
  Feed(decoder, sink, mvn.Whole(41, rotations, Vec3(0.5f, -2.0f, 0.9f)));
  ASSERT_EQ(sink.poses.size(), 1u);
  const RecordingSink::Pose& pose = sink.poses[0];
  EXPECT_EQ(pose.stream, "xsens:Performer");
  EXPECT_EQ(pose.sequence, 41u);
  EXPECT_EQ(pose.capture_time_ns, 41 * 16'666'667 / 1'000'000 * 1'000'000u);
  EXPECT_EQ(pose.root, Vec3(0.5f, -2.0f, 0.9f));
  ASSERT_EQ(pose.rotations.size(), 23u);
  for (size_t j = 0; j < 23; ++j) EXPECT_TRUE(test::RotationNear(pose.rotations[j], rotations[j], 2e-6)) << j;
  // The meta data and T-pose repeat: the same fingerprint, so the engine reads nothing again.
  FeedAll(decoder, sink, mvn.Describe());
  for (const auto& a : sink.announcements) EXPECT_EQ(a.fingerprint, sink.announcements[0].fingerprint);
  EXPECT_EQ(sink.total_drops(), 0u);
}

TEST(Xsens, HandBuiltGlobalRotationsBecomeLocalOnes) {
  // The Pelvis turned 90 degrees about Z (up), L5 (its child) turned 90 degrees about X in the world:
  // L5's local rotation is the Pelvis' inverse times its own. Quaternions are w, x, y, z on the wire.
  const float h = std::sqrt(0.5f);
  Writer w;
  for (int id = 1; id <= 23; ++id) {
    if (id == 1) w.Item(id, Vec3(1.0f, 2.0f, 0.9f), h, 0, 0, h);
    else if (id == 2) w.Item(id, Vec3(1.0f, 2.0f, 1.0f), h, h, 0, 0);
    else w.Item(id, Vec3(0.0f), h, 0, 0, h);  // the rest turned with the Pelvis: locally still
  }
  HeaderFields f;
  f.items = 23;
  f.sample = 7;
  f.time_ms = 1234;
  xsens::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, Mxtp(f, w.b));
  ASSERT_EQ(sink.poses.size(), 1u);
  const RecordingSink::Pose& p = sink.poses[0];
  EXPECT_EQ(p.stream, "xsens:0");
  EXPECT_EQ(p.capture_time_ns, 1'234'000'000u);
  EXPECT_EQ(p.root, Vec3(1.0f, 2.0f, 0.9f));
  EXPECT_TRUE(test::RotationNear(p.rotations[0], Quat{0, 0, h, h}, 1e-6));
  const Quat pelvis{0, 0, h, h}, l5{h, 0, 0, h}, inverse_l5{-h, 0, 0, h};
  EXPECT_TRUE(test::RotationNear(p.rotations[1], Quat{0, 0, -h, h} * l5, 1e-6));
  // L5's X axis is the world's X: seen from the Pelvis, turned a quarter about Z, it is -Y.
  EXPECT_NEAR(glm::length(Rotate(pelvis, Vec3(0.0f, -1.0f, 0.0f)) - Vec3(1.0f, 0.0f, 0.0f)), 0.0f, 1e-6);
  EXPECT_NEAR(glm::length(Rotate(p.rotations[1], Vec3(1.0f, 0.0f, 0.0f)) - Vec3(0.0f, -1.0f, 0.0f)), 0.0f, 1e-6);
  EXPECT_TRUE(test::RotationNear(p.rotations[2], inverse_l5 * pelvis, 1e-6));  // L3, turned with the Pelvis, under L5
  EXPECT_TRUE(test::RotationNear(p.rotations[5], kIdentityQuat, 1e-6));        // Neck under T8, both turned alike
  // Before any T-pose: the built-in one.
  ASSERT_EQ(sink.skeletons.size(), 1u);
  EXPECT_EQ(sink.skeletons[0], XsensSkeleton());
}

TEST(Xsens, DecodingASampleAllocatesNothing) {
  Emulated mvn;
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, mvn.Describe());
  Bytes whole = mvn.Whole(0, SomeRotations(23));
  std::vector<Bytes> split = Emulated(XsensSkeleton(), {10, false, false}).Frame(0, SomeRotations(23), Vec3(0.0f, 0.0f, 0.9f));
  ASSERT_EQ(split.size(), 3u);
  FeedAll(decoder, sink, split);  // the split character's first sample
  struct CountingSink final : IngressSink {
    uint64_t poses = 0, announcements = 0, drops = 0;
    void OnPose(SourcePose&, const Datagram&) override { ++poses; }
    void OnSkeleton(const SkeletonAnnouncement&, const Datagram&) override { ++announcements; }
    void OnControl(const ControlRequest&, const Datagram&) override {}
    void OnDrop(DropReason) override { ++drops; }
  } counting;
  const uint64_t before = test::Allocations();
  for (uint32_t n = 1; n <= 100; ++n) {
    // A second each: every pose is announced again too.
    Datagram d{whole, net::Endpoint::LoopbackV4(50000), 1'000'000 + uint64_t{n} * 1'000'000'000, false, 0};
    for (int b = 0; b < 4; ++b) whole[6 + b] = static_cast<uint8_t>(n >> (24 - 8 * b));
    decoder.Decode(d, counting);
    for (Bytes& part : split) {
      for (int b = 0; b < 4; ++b) part[6 + b] = static_cast<uint8_t>(n >> (24 - 8 * b));
      Datagram p{part, net::Endpoint::LoopbackV4(50000), d.receive_ns, false, 0};
      decoder.Decode(p, counting);
    }
  }
  EXPECT_EQ(test::Allocations(), before);
  EXPECT_EQ(counting.poses, 200u);
  EXPECT_EQ(counting.announcements, 100u);
  EXPECT_EQ(counting.drops, 0u);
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

TEST(Xsens, RestartsAreNewSessionsOfTheSameStream) {
  Emulated mvn;
  const std::vector<Quat> rest(23, kIdentityQuat);
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, mvn.Describe());
  Feed(decoder, sink, mvn.Whole(9, rest));
  Feed(decoder, sink, mvn.Whole(10, rest));
  Feed(decoder, sink, mvn.Whole(3, rest));  // the sample counter goes back: MVN counts again
  Feed(decoder, sink, mvn.Frame(4, rest, Vec3(0.0f), 1'000'000).at(0));  // the time code goes back
  Feed(decoder, sink, mvn.Whole(5, rest), 50001);  // another source port: MVN's new socket
  Feed(decoder, sink, mvn.Whole(6, rest), 50001);
  ASSERT_EQ(sink.poses.size(), 6u);
  EXPECT_EQ(sink.poses[0].session, sink.poses[1].session);
  EXPECT_EQ(sink.poses[1].sequence, 10u);
  EXPECT_NE(sink.poses[2].session, sink.poses[1].session);
  EXPECT_EQ(sink.poses[2].sequence, 3u);
  EXPECT_NE(sink.poses[3].session, sink.poses[2].session);
  EXPECT_NE(sink.poses[4].session, sink.poses[3].session);
  EXPECT_EQ(sink.poses[5].session, sink.poses[4].session);
  for (const auto& p : sink.poses) EXPECT_EQ(p.stream, "xsens:Performer");
  // The counter wrapping around is no restart: the sequence goes on past 2^32.
  Feed(decoder, sink, mvn.Frame(0xFFFFFFFFu, rest, Vec3(0.0f), 2'000'000'000).at(0), 50001);
  Feed(decoder, sink, mvn.Frame(0x100000000u, rest, Vec3(0.0f), 2'000'000'000).at(0), 50001);
  ASSERT_EQ(sink.poses.size(), 8u);
  EXPECT_NE(sink.poses[6].session, sink.poses[5].session);  // 0xFFFFFFFF is behind 6: MVN counting again
  EXPECT_EQ(sink.poses[7].session, sink.poses[6].session);
  EXPECT_EQ(sink.poses[7].sequence, 0x100000000u);
}

TEST(Xsens, ANewTPoseIsANewSkeletonAndItsPointsAreTheTips) {
  Emulated mvn;
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, mvn.Describe());
  Feed(decoder, sink, mvn.Whole(1, SomeRotations(23)));
  const uint64_t first = sink.announcements.back().fingerprint;
  // Another performer's proportions: a new fingerprint, the offsets the differences of the origins.
  Skeleton taller = [] {
    SkeletonBuilder b("xsens");
    b.SetAxes(kXsensAxes);
    for (const Joint& j : XsensSkeleton().joints()) {
      b.Add(j.name, j.parent < 0 ? "" : XsensSkeleton()[j.parent].name, j.offset * 1.25f, kIdentityQuat, j.end_site);
    }
    return b.Build().value();
  }();
  Emulated tall(taller);
  const std::vector<Bytes> described = tall.Describe();
  ASSERT_EQ(described.size(), 3u);  // meta data, the segments, the points
  Feed(decoder, sink, described[1]);
  const RecordingSink::Announcement& segments = sink.announcements.back();
  EXPECT_NE(segments.fingerprint, first);
  for (size_t j = 0; j < 23; ++j) EXPECT_EQ(segments.skeleton[j].offset, taller[j].offset) << taller[j].name;
  // The new calibration's points have not come yet: the built-in character's tips.
  for (size_t j = 0; j < 23; ++j) EXPECT_EQ(segments.skeleton[j].end_site, XsensSkeleton()[j].end_site) << taller[j].name;
  Feed(decoder, sink, described[2]);
  EXPECT_EQ(sink.skeletons.back(), taller);
  // The frames that follow are of another skeleton: a new session.
  Feed(decoder, sink, tall.Whole(2, SomeRotations(23)));
  EXPECT_NE(sink.poses.back().session, sink.poses.front().session);
  // The same T-pose again changes nothing.
  const size_t versions = sink.announcements.size();
  FeedAll(decoder, sink, tall.Describe());
  for (size_t i = versions; i < sink.announcements.size(); ++i) EXPECT_EQ(sink.announcements[i].fingerprint, sink.announcements[versions - 1].fingerprint);
  EXPECT_EQ(sink.total_drops(), 0u);
}

TEST(Xsens, CentimetresAreTakenForWhatTheyAre) {
  emulators::XsensStreamOptions cm;
  cm.centimetres = true;
  const std::vector<Quat> rotations = SomeRotations(23);
  for (const bool described : {true, false}) {
    Emulated mvn(XsensSkeleton(), cm);
    xsens::Decoder decoder;
    RecordingSink sink;
    if (described) FeedAll(decoder, sink, mvn.Describe());  // judged by the T-pose, else by the first pose
    Feed(decoder, sink, mvn.Whole(1, rotations, Vec3(0.0f, 0.0f, 0.932f)));
    ASSERT_EQ(sink.poses.size(), 1u);
    const Skeleton& s = sink.skeletons.back();
    EXPECT_EQ(s.axes().units_per_meter, 100.0) << described;
    for (size_t j = 0; j < 23; ++j) EXPECT_NEAR(glm::length(s[j].offset - XsensSkeleton()[j].offset * 100.0f), 0.0f, 1e-4) << j;
    EXPECT_NEAR(sink.poses[0].root.z, 93.2f, 1e-4);
    for (size_t j = 0; j < 23; ++j) EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[j], rotations[j], 2e-6));
  }
  // Metres are judged metres; the listener's unit is taken as said.
  Emulated metres;
  xsens::Decoder judged;
  RecordingSink sink;
  FeedAll(judged, sink, metres.Describe());
  EXPECT_EQ(sink.skeletons.back().axes().units_per_meter, 1.0);
  xsens::DecoderOptions said;
  said.units_per_meter = 100.0;
  xsens::Decoder told(said);
  FeedAll(told, sink, metres.Describe());
  EXPECT_EQ(sink.skeletons.back().axes().units_per_meter, 100.0);
}

// World positions of a skeleton's joints in a pose, in metres in MVN's axes.
std::vector<glm::dvec3> WorldPositions(const Skeleton& s, const std::vector<Quat>& local, Vec3 root) {
  const glm::dmat3 to_mvn = ConversionMatrix(s.axes(), AxisConvention{Axis::kPosZ, Axis::kPosX, Handedness::kRight, 1.0});
  std::vector<glm::dquat> world(s.size());
  std::vector<glm::dvec3> position(s.size());
  for (size_t j = 0; j < s.size(); ++j) {
    const int p = s[j].parent;
    world[j] = (p < 0 ? glm::dquat(1, 0, 0, 0) : world[static_cast<size_t>(p)]) * ToGlmD(local[j]);
    position[j] = p < 0 ? glm::dvec3(root) : position[static_cast<size_t>(p)] + world[static_cast<size_t>(p)] * glm::dvec3(s[j].offset);
  }
  for (glm::dvec3& x : position) x = to_mvn * x;
  return position;
}

TEST(Xsens, UnityPosesPlaceTheBodyWhereQuaternionPosesDo) {
  emulators::XsensStreamOptions unity;
  unity.unity = true;
  Emulated mvn(XsensSkeleton(), unity);
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, mvn.Describe());
  const std::vector<Quat> rotations = SomeRotations(23);
  const Vec3 root(0.3f, -0.4f, 0.95f);
  Feed(decoder, sink, mvn.Whole(1, rotations, root));
  ASSERT_EQ(sink.poses.size(), 1u);
  const Skeleton& s = sink.skeletons.back();
  EXPECT_EQ(s.axes(), kUnityAxes);
  ASSERT_EQ(s.size(), 23u);
  // Every joint of the Unity pose on its Unity skeleton lands where the pose puts it on MVN's.
  const std::vector<glm::dvec3> want = WorldPositions(XsensSkeleton(), rotations, root);
  const std::vector<glm::dvec3> got = WorldPositions(s, sink.poses[0].rotations, sink.poses[0].root);
  for (size_t j = 0; j < 23; ++j) EXPECT_LT(glm::length(got[j] - want[j]), 1e-5) << s[j].name;
  // Quaternion poses of the same character then are a second pose type: dropped while Unity's come.
  Emulated quaternions;
  Feed(decoder, sink, quaternions.Whole(2, rotations), 50000, 1'500'000);
  EXPECT_EQ(sink.dropped(DropReason::kXsensType), 1u);
  // A second later, Unity's have stopped: the quaternion poses are taken, with MVN's axes.
  Feed(decoder, sink, quaternions.Whole(3, rotations), 50000, 1'100'000'000);
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_EQ(sink.skeletons.back(), XsensSkeleton());
  EXPECT_NE(sink.poses[1].session, sink.poses[0].session);
}

TEST(Xsens, FingersAreJointsAndPropsAreSkipped) {
  Emulated gloved(XsensSkeletonWithFingers());
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, gloved.Describe());
  EXPECT_EQ(sink.skeletons.back(), XsensSkeletonWithFingers());
  const std::vector<Quat> rotations = SomeRotations(63);
  Bytes pose = gloved.Whole(1, rotations);
  ASSERT_EQ(pose[11], 63);
  ASSERT_EQ(pose[19], 40);
  Feed(decoder, sink, pose);
  ASSERT_EQ(sink.poses.size(), 1u);
  ASSERT_EQ(sink.poses[0].rotations.size(), 63u);
  for (size_t j = 0; j < 63; ++j) EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[j], rotations[j], 4e-6)) << j;
  // Two props after the body, the fingers renumbered after them, as MVN lays them out.
  Bytes with_props(pose.begin(), pose.begin() + 24 + 23 * 32);
  Writer props;
  props.Item(24, Vec3(1.5f, -2.5f, 0.75f), std::sqrt(0.5f), std::sqrt(0.5f), 0, 0);
  props.Item(25, Vec3(1.5f, -2.5f, 0.75f), std::numeric_limits<float>::quiet_NaN(), 0, 0, 0);  // not read
  with_props.insert(with_props.end(), props.b.begin(), props.b.end());
  for (size_t i = 23; i < 63; ++i) {
    Bytes item(pose.begin() + static_cast<long>(24 + i * 32), pose.begin() + static_cast<long>(24 + (i + 1) * 32));
    item[3] = static_cast<uint8_t>(item[3] + 2);
    with_props.insert(with_props.end(), item.begin(), item.end());
  }
  with_props[11] = 65;
  with_props[18] = 2;
  with_props[6 + 3] = 2;  // the next sample
  const uint16_t size = static_cast<uint16_t>(with_props.size() - 24);
  with_props[22] = static_cast<uint8_t>(size >> 8), with_props[23] = static_cast<uint8_t>(size);
  Feed(decoder, sink, with_props);
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_EQ(sink.poses[1].rotations, sink.poses[0].rotations);
  EXPECT_EQ(sink.total_drops(), 0u);
  // Gloves taken off: 23 segments, another skeleton, re-announced, a new session.
  Emulated bare;
  const size_t announced = sink.announcements.size();
  Feed(decoder, sink, bare.Whole(3, SomeRotations(23)));
  ASSERT_EQ(sink.announcements.size(), announced + 1);
  const Skeleton& body = sink.skeletons.back();
  ASSERT_EQ(body.size(), 23u);
  for (size_t j = 0; j < 23; ++j) EXPECT_EQ(body[j].offset, XsensSkeleton()[j].offset);
  EXPECT_NE(sink.poses.back().session, sink.poses[1].session);
}

TEST(Xsens, CharactersAreStreamsOfTheirOwn) {
  // Two suits and an object on one port, as the public three-character scene has them.
  Emulated first(XsensSkeleton(), {}, 0, "Anna"), second(XsensSkeletonWithFingers(), {}, 1, "Ben");
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, first.Describe());
  FeedAll(decoder, sink, second.Describe());
  HeaderFields object;
  object.character = 2;
  object.items = 1;
  object.fingers = 0;
  Writer one;
  one.Item(1, Vec3(0.2f, 0.3f, 1.1f), 0, 0, 0, 1);
  for (uint32_t n = 1; n <= 3; ++n) {
    Feed(decoder, sink, first.Whole(n, SomeRotations(23)));
    Feed(decoder, sink, second.Whole(n, SomeRotations(63)));
    object.sample = n;
    Feed(decoder, sink, Mxtp(object, one.b));
  }
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.poses.size(), 9u);
  for (size_t i = 0; i < 9; i += 3) {
    EXPECT_EQ(sink.poses[i].stream, "xsens:Anna");
    EXPECT_EQ(sink.poses[i].rotations.size(), 23u);
    EXPECT_EQ(sink.poses[i + 1].stream, "xsens:Ben");
    EXPECT_EQ(sink.poses[i + 1].rotations.size(), 63u);
    EXPECT_EQ(sink.poses[i + 2].stream, "xsens:2");
    ASSERT_EQ(sink.poses[i + 2].rotations.size(), 1u);
    EXPECT_EQ(sink.poses[i + 2].root, Vec3(0.2f, 0.3f, 1.1f));
    EXPECT_TRUE(test::RotationNear(sink.poses[i + 2].rotations[0], Quat{0, 0, 1, 0}, 1e-7));
  }
  EXPECT_EQ(sink.announcements.back().stream, "xsens:2");
  EXPECT_EQ(sink.skeletons.back().size(), 1u);
  EXPECT_EQ(sink.skeletons.back()[0].name, "Object");
  // Whatever an object's T-pose names, it stays one joint.
  HeaderFields scale = object;
  scale.type = "13";
  Writer segment;
  segment.U32(1);
  segment.Text("Pelvis");
  segment.F32(1), segment.F32(2), segment.F32(3);
  segment.U32(0);
  Feed(decoder, sink, Mxtp(scale, segment.b));
  EXPECT_EQ(sink.total_drops(), 0u);
  EXPECT_EQ(sink.announcements.back().stream, "xsens:2");
  EXPECT_EQ(sink.skeletons.back().size(), 1u);
  // Ben drops out for three seconds and comes back: the same stream, announced again before its pose
  // (the engine may have forgotten it), and the same session as the counter went on.
  for (uint32_t n = 4; n <= 6; ++n) Feed(decoder, sink, first.Whole(n, SomeRotations(23)), 50000, n * 1'000'000'000ull);
  const size_t announced = sink.announcements.size();
  Feed(decoder, sink, second.Whole(200, SomeRotations(63)), 50000, 7'000'000'000ull);
  ASSERT_GT(sink.announcements.size(), announced);
  EXPECT_EQ(sink.announcements.back().stream, "xsens:Ben");
  EXPECT_EQ(sink.poses.back().stream, "xsens:Ben");
  EXPECT_EQ(sink.poses.back().session, sink.poses[1].session);
  EXPECT_EQ(sink.poses.back().sequence, 200u);
  const std::string summary = decoder.Summary();
  EXPECT_NE(summary.find("xsens character 0 from 127.0.0.1: stream xsens:Anna, 6 samples, 23 segments in m, quaternion poses"),
            std::string::npos)
      << summary;
  EXPECT_NE(summary.find("xsens character 1 from 127.0.0.1: stream xsens:Ben, 4 samples, 63 segments"), std::string::npos) << summary;
  EXPECT_NE(summary.find("xsens character 2 from 127.0.0.1: stream xsens:2, 3 samples, 1 segments"), std::string::npos) << summary;
}

TEST(Xsens, NamesNameStreamsOncePerHost) {
  Emulated a(XsensSkeleton(), {}, 0, "Actor"), b(XsensSkeleton(), {}, 1, "Actor");
  xsens::Decoder decoder;
  RecordingSink sink;
  FeedAll(decoder, sink, a.Describe());
  FeedAll(decoder, sink, b.Describe());
  Feed(decoder, sink, a.Whole(1, SomeRotations(23)));
  Feed(decoder, sink, b.Whole(1, SomeRotations(23)));
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_EQ(sink.poses[0].stream, "xsens:Actor");
  EXPECT_EQ(sink.poses[1].stream, "xsens:Actor:1");
  // Another host's character of the same name is the same performer's stream (the engine keeps it to one host).
  FeedAll(decoder, sink, b.Describe(), 50000, 1'000'000, 7);
  EXPECT_EQ(sink.announcements.back().stream, "xsens:Actor");
  // A name that makes too long a stream name is refused; the stream keeps its name.
  Emulated long_name(XsensSkeleton(), {}, 0, std::string(300, 'x'));
  EXPECT_EQ(OnlyDrop({}, long_name.Describe()[0]), DropReason::kStreamName);
  // Renamed in MVN: another stream.
  Emulated renamed(XsensSkeleton(), {}, 0, "Carla");
  FeedAll(decoder, sink, renamed.Describe());
  Feed(decoder, sink, renamed.Whole(2, SomeRotations(23)));
  EXPECT_EQ(sink.poses.back().stream, "xsens:Carla");
  EXPECT_NE(sink.poses.back().session, sink.poses[0].session);
  // The time code datagram is kept for the summary.
  HeaderFields tc;
  tc.type = "25";
  Writer code;
  code.Text("01:02:03.456");
  Feed(decoder, sink, Mxtp(tc, code.b));
  Bytes bare = Mxtp(tc, Bytes(code.b.begin() + 4, code.b.end()));  // the specification's 12 bytes, no length
  bare[24] = '1';
  Feed(decoder, sink, bare);
  EXPECT_NE(decoder.Summary().find("stream xsens:Carla, 2 samples, 23 segments in m, quaternion poses, time code 11:02:03.456"),
            std::string::npos)
      << decoder.Summary();
}

TEST(Xsens, APoseCarriesTheTimeCodeOfItsSample) {
  xsens::Decoder decoder;
  RecordingSink sink;
  Emulated mvn;
  FeedAll(decoder, sink, mvn.Describe());
  Feed(decoder, sink, mvn.Whole(30, SomeRotations(23)));
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_EQ(sink.poses.back().timecode.kind, timing::SourceTimecode::Kind::kNone) << "no time code datagram yet";
  // Sample 60 is at 1000 ms of the recording clock; its time code datagram says 11:02:03.456.
  HeaderFields tc;
  tc.type = "25";
  tc.sample = 60;
  tc.time_ms = 1000;
  Writer code;
  code.Text("11:02:03.456");
  Feed(decoder, sink, Mxtp(tc, code.b));
  constexpr uint64_t kAt = ((11 * 60 + 2) * 60 + 3) * 1000 + 456;  // ms since midnight
  Feed(decoder, sink, mvn.Whole(60, SomeRotations(23)));
  ASSERT_EQ(sink.poses.size(), 2u);
  ASSERT_EQ(sink.poses.back().timecode.kind, timing::SourceTimecode::Kind::kInstant);
  EXPECT_EQ(sink.poses.back().timecode.instant_ns, kAt * 1'000'000);
  // A later sample without one of its own: the time code plus the recording clock's time since.
  Feed(decoder, sink, mvn.Whole(120, SomeRotations(23)));
  ASSERT_EQ(sink.poses.size(), 3u);
  EXPECT_EQ(sink.poses.back().timecode.instant_ns, (kAt + 1000) * 1'000'000);
  const timing::TimecodeRate r25 = timing::ParseTimecodeRate("25", false).value();
  EXPECT_EQ(timing::FormatTimecode(timing::Conform(sink.poses.back().timecode, r25).value()), "11:02:04:11");
  // The recording clock went back (a new recording): the old time code says nothing of it.
  Feed(decoder, sink, mvn.Whole(30, SomeRotations(23)));
  ASSERT_EQ(sink.poses.size(), 4u);
  EXPECT_EQ(sink.poses.back().timecode.kind, timing::SourceTimecode::Kind::kNone);
}

TEST(Xsens, CharactersAreBoundedAndASilentOneMakesRoom) {
  xsens::DecoderOptions options;
  options.max_characters = 2;
  options.character_timeout_ns = 1'000'000'000;
  xsens::Decoder decoder(options);
  RecordingSink sink;
  std::vector<Emulated> mvn;
  for (uint32_t id = 0; id < 3; ++id) mvn.emplace_back(XsensSkeleton(), emulators::XsensStreamOptions{}, id, "P" + std::to_string(id));
  Feed(decoder, sink, mvn[0].Whole(1, SomeRotations(23)), 50000, 1'000);
  Feed(decoder, sink, mvn[1].Whole(1, SomeRotations(23)), 50000, 1'000);
  Feed(decoder, sink, mvn[2].Whole(1, SomeRotations(23)), 50000, 1'000);
  EXPECT_EQ(sink.dropped(DropReason::kSourceSenders), 1u);
  EXPECT_EQ(sink.poses.size(), 2u);
  Feed(decoder, sink, mvn[0].Whole(2, SomeRotations(23)), 50000, 1'500'000'000);
  Feed(decoder, sink, mvn[2].Whole(2, SomeRotations(23)), 50000, 1'600'000'000);
  ASSERT_EQ(sink.poses.size(), 4u);
  EXPECT_EQ(sink.poses[3].stream, "xsens:2");
  EXPECT_EQ(decoder.Summary().find("xsens character 1 "), std::string::npos) << decoder.Summary();
}

TEST(Xsens, TheListenerTakesItsSettings) {
  const ListenerKind& kind = *FindListenerKind("xsens").value();
  EXPECT_EQ(kind.default_port, 9763);
  EXPECT_EQ(kind.flag, "xsens-in");
  const auto make = [&](std::vector<std::pair<std::string, std::string>> options) {
    ListenerSettings settings;
    settings.options = std::move(options);
    return kind.make(settings);
  };
  EXPECT_TRUE(make({}).ok());
  EXPECT_TRUE(make({{"character", "7"}, {"unit", "cm"}}).ok());
  EXPECT_TRUE(make({{"unit", "auto"}}).ok());
  for (const char* bad : {"256", "-1", "x", "", "1.5", "+3"}) {
    Result<std::unique_ptr<IngressDecoder>> made = make({{"character", bad}});
    ASSERT_FALSE(made.ok()) << bad;
    EXPECT_NE(made.message().find("character must be a whole number from 0 to 255"), std::string::npos) << made.message();
  }
  Result<std::unique_ptr<IngressDecoder>> unit = make({{"unit", "inch"}});
  ASSERT_FALSE(unit.ok());
  EXPECT_NE(unit.message().find("unit must be m, cm or auto, not 'inch'"), std::string::npos);
  // `character 1`: only character 1's datagrams; `unit cm`: its positions are centimetres.
  Result<std::unique_ptr<IngressDecoder>> made = make({{"character", "1"}, {"unit", "cm"}});
  ASSERT_TRUE(made.ok());
  IngressDecoder& decoder = **made;
  RecordingSink sink;
  Emulated zero(XsensSkeleton(), {}, 0), one(XsensSkeleton(), {}, 1);
  for (Emulated* e : {&zero, &one}) {
    for (Bytes b : e->Describe()) {
      Datagram d{b, net::Endpoint::LoopbackV4(50000), 1, false, 0};
      decoder.Decode(d, sink);
    }
  }
  EXPECT_EQ(sink.dropped(DropReason::kXsensCharacter), 3u);
  ASSERT_FALSE(sink.skeletons.empty());
  EXPECT_EQ(sink.skeletons.back().axes().units_per_meter, 100.0);
  for (const auto& a : sink.announcements) EXPECT_EQ(a.stream, "xsens:Performer");
}

TEST(Xsens, TheEmulatorTakesOnlyMvnsSkeleton) {
  EXPECT_TRUE(emulators::MakeXsens(XsensSkeleton(), {}).ok());
  EXPECT_TRUE(emulators::MakeXsens(XsensSkeletonWithFingers(), {}).ok());
  SkeletonBuilder other("other");
  other.Add("Hips", "", Vec3(0.0f));
  EXPECT_FALSE(emulators::MakeXsens(other.Build().value(), {}).ok());
  emulators::Actor big;
  big.id = 256;
  EXPECT_FALSE(emulators::MakeXsens(XsensSkeleton(), big).ok());
  emulators::XsensStreamOptions unity;
  unity.unity = true;
  EXPECT_FALSE(emulators::MakeXsensWith(XsensSkeletonWithFingers(), {}, unity).ok());
}

}  // namespace
}  // namespace animera
