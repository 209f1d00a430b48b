// SPDX-License-Identifier: MIT
//
// Inspect, the verification every native datagram passes before it is read (native_test_messages.h): good
// messages, short, oversize, unknown, truncated, lying and random ones, never a crash.
#include "native_test_messages.h"

namespace animera::native {
namespace {

using namespace wire_test;

// --- Inspect: identification ------------------------------------------------------------------------

TEST(WireInspect, GoodMessagesHaveTheirKind) {
  for (const Sample& s : AllSamples()) {
    SCOPED_TRACE(s.name);
    const Inspection in = InspectBytes(s.bytes);
    EXPECT_EQ(in.kind, s.kind);
    EXPECT_EQ(in.drop, DropReason::kNone);
    EXPECT_EQ(std::memcmp(s.bytes.data() + 4, IdentifierOf(s.kind), 4), 0);
  }
}

TEST(WireInspect, EmptyDatagram) {
  const Inspection in = Inspect({});
  EXPECT_EQ(in.kind, MessageKind::kUnknown);
  EXPECT_EQ(in.drop, DropReason::kEmpty);
}

TEST(WireInspect, ShortDatagrams) {
  const Buffer frame = SourceFrameBytes();
  for (size_t n = 1; n <= 7; ++n) {
    const Inspection in = Inspect(std::span<const uint8_t>(frame.data(), n));
    EXPECT_EQ(in.kind, MessageKind::kUnknown) << n;
    EXPECT_EQ(in.drop, DropReason::kTooShort) << n;
  }
  // Eight bytes hold a root offset and an identifier, so they reach the verifier.
  Buffer eight = {0, 0, 0, 0, 'A', 'M', 'S', 'F'};
  EXPECT_EQ(InspectBytes(eight).kind, MessageKind::kSourceFrame);
  EXPECT_EQ(InspectBytes(eight).drop, DropReason::kMalformed);
}

TEST(WireInspect, OversizeDatagram) {
  // A valid frame followed by padding: accepted up to the largest UDP payload, refused past it.
  Buffer bytes = SourceFrameBytes();
  bytes.resize(kMaxDatagram, 0);
  EXPECT_EQ(InspectBytes(bytes).drop, DropReason::kNone);
  bytes.push_back(0);
  EXPECT_EQ(InspectBytes(bytes).kind, MessageKind::kUnknown);
  EXPECT_EQ(InspectBytes(bytes).drop, DropReason::kTooLarge);
  bytes.resize(1 << 20);
  EXPECT_EQ(InspectBytes(bytes).drop, DropReason::kTooLarge);
}

TEST(WireInspect, UnknownIdentifiers) {
  for (const char* id : {"AMXX", "amsf", "AMS\0", "FSMA", "\xff\xff\xff\xff"}) {
    Buffer bytes = SourceFrameBytes();
    std::memcpy(bytes.data() + 4, id, 4);
    const Inspection in = InspectBytes(bytes);
    EXPECT_EQ(in.kind, MessageKind::kUnknown) << id;
    EXPECT_EQ(in.drop, DropReason::kUnknownIdentifier) << id;
  }
  // A FlatBuffer finished without an identifier is not ours either.
  flatbuffers::FlatBufferBuilder b;
  b.Finish(fb::CreateStatsRequest(b, 1));
  EXPECT_EQ(Inspect(Bytes(b)).drop, DropReason::kUnknownIdentifier);
}

TEST(WireInspect, IdentifierOfAnotherMessageIsMalformed) {
  // An announcement stamped as a frame: the identifier decides the kind, and the verifier finds the
  // frame's required rotations missing.
  Buffer bytes = AnnouncementBytes();
  std::memcpy(bytes.data() + 4, "AMSF", 4);
  const Inspection in = InspectBytes(bytes);
  EXPECT_EQ(in.kind, MessageKind::kSourceFrame);
  EXPECT_EQ(in.drop, DropReason::kMalformed);
}

// --- Inspect: malformed buffers ---------------------------------------------------------------------

TEST(WireInspect, TruncatedAtEveryLengthIsRejectedWithoutCrashing) {
  for (const Sample& s : AllSamples()) {
    SCOPED_TRACE(s.name);
    size_t malformed = 0;
    for (size_t n = 0; n < s.bytes.size(); ++n) {
      const Guarded g(std::span<const uint8_t>(s.bytes.data(), n));
      const Inspection in = Inspect(g.span());
      ExpectConsistent(g.span(), in);
      if (n == 0) {
        EXPECT_EQ(in.drop, DropReason::kEmpty);
      } else if (n < 8) {
        EXPECT_EQ(in.drop, DropReason::kTooShort) << n;
      } else {
        EXPECT_EQ(in.kind, s.kind) << n;
      }
      if (n < 8) continue;
      if (in.drop == DropReason::kMalformed) {
        ++malformed;
        continue;
      }
      // The builder pads after the first object it writes (which ends the buffer), and cutting only
      // padding leaves a whole message: that is the one truncation allowed to verify.
      EXPECT_EQ(in.drop, DropReason::kNone) << n;
      for (size_t i = n; i < s.bytes.size(); ++i) EXPECT_EQ(s.bytes[i], 0) << "cut at " << n << " dropped data";
    }
    EXPECT_GT(malformed, 0u);
    EXPECT_GE(malformed + 8 + 3, s.bytes.size());  // at most 3 bytes of trailing padding
  }
}

TEST(WireInspect, SourceFrameTruncationsAreAllMalformed) {
  // The frame's last object is a 7-character stream name plus terminator: no padding to cut.
  const Buffer bytes = SourceFrameBytes();
  for (size_t n = 8; n < bytes.size(); ++n) {
    const Guarded g(std::span<const uint8_t>(bytes.data(), n));
    EXPECT_EQ(Inspect(g.span()).drop, DropReason::kMalformed) << n;
  }
}

size_t OffsetIn(const Buffer& bytes, const void* p) {
  return static_cast<size_t>(static_cast<const uint8_t*>(p) - bytes.data());
}

void PatchU32(Buffer& bytes, size_t at, uint32_t value) { std::memcpy(bytes.data() + at, &value, sizeof value); }

TEST(WireInspect, VectorLengthThatLiesIsMalformed) {
  const Buffer good = SourceFrameBytes();
  const fb::SourceFrame* f = fb::GetSourceFrame(good.data());
  // A Vector's address is its 32-bit length field.
  const size_t rotations_at = OffsetIn(good, f->rotations());
  const size_t stream_at = OffsetIn(good, f->stream());
  const uint32_t rotations_len = f->rotations()->size();
  // The most rotations that fit between the vector's data and the end of the buffer.
  const uint32_t room = static_cast<uint32_t>((good.size() - rotations_at - 4) / sizeof(fb::Quat));
  for (uint32_t lie : {room + 1, static_cast<uint32_t>(good.size()), 0x0fffffffu, 0x7fffffffu, 0xffffffffu}) {
    Buffer bad = good;
    PatchU32(bad, rotations_at, lie);
    EXPECT_EQ(InspectBytes(bad).drop, DropReason::kMalformed) << "rotations length " << lie;
  }
  const uint32_t chars = static_cast<uint32_t>(good.size() - stream_at - 4);  // room for text and terminator
  for (uint32_t lie : {chars, chars + 1, 0x7fffffffu, 0xffffffffu}) {
    Buffer bad = good;
    PatchU32(bad, stream_at, lie);
    EXPECT_EQ(InspectBytes(bad).drop, DropReason::kMalformed) << "stream length " << lie;
  }
  // A length that still ends inside the buffer verifies: the verifier checks bounds, not meaning, and
  // the server's joint count check is what catches it (kJointCountMismatch).
  for (uint32_t within : {rotations_len - 1, room}) {
    Buffer other = good;
    PatchU32(other, rotations_at, within);
    ASSERT_EQ(InspectBytes(other).drop, DropReason::kNone) << within;
    EXPECT_EQ(Rotations(*fb::GetSourceFrame(other.data())).size(), within);
  }
}

TEST(WireInspect, OffsetsThatLieAreMalformed) {
  const Buffer good = SourceFrameBytes();
  uint32_t root;
  std::memcpy(&root, good.data(), sizeof root);
  for (uint32_t lie : {static_cast<uint32_t>(good.size()), static_cast<uint32_t>(good.size() - 2), 0xfffffff0u, 1u, 0u}) {
    Buffer bad = good;
    PatchU32(bad, 0, lie);
    EXPECT_EQ(InspectBytes(bad).drop, DropReason::kMalformed) << "root offset " << lie;
  }
  // The root table's vtable offset (a signed distance back to the vtable) pointing outside.
  for (int32_t lie : {int32_t{1} << 30, -(int32_t{1} << 30), static_cast<int32_t>(good.size())}) {
    Buffer bad = good;
    std::memcpy(bad.data() + root, &lie, sizeof lie);
    EXPECT_EQ(InspectBytes(bad).drop, DropReason::kMalformed) << "vtable offset " << lie;
  }
}

// Tables missing a required field are ended with EndTable(start_) rather than the generated Finish(),
// which asserts (in a debug build) that required fields are present.
TEST(WireInspect, SourceFrameMissingRequiredFieldIsMalformed) {
  {
    flatbuffers::FlatBufferBuilder fbb;
    const std::vector<fb::Quat> q(3, fb::Quat(0, 0, 0, 1));
    const auto rotations = fbb.CreateVectorOfStructs(q);
    fb::SourceFrameBuilder frame(fbb);
    frame.add_sequence(5);
    frame.add_rotations(rotations);
    fbb.Finish(flatbuffers::Offset<fb::SourceFrame>(fbb.EndTable(frame.start_)), fb::SourceFrameIdentifier());
    const Inspection in = Inspect(Bytes(fbb));
    EXPECT_EQ(in.kind, MessageKind::kSourceFrame);
    EXPECT_EQ(in.drop, DropReason::kMalformed) << "no stream";
  }
  {
    flatbuffers::FlatBufferBuilder fbb;
    const auto stream = fbb.CreateString("s");
    fb::SourceFrameBuilder frame(fbb);
    frame.add_stream(stream);
    fbb.Finish(flatbuffers::Offset<fb::SourceFrame>(fbb.EndTable(frame.start_)), fb::SourceFrameIdentifier());
    EXPECT_EQ(Inspect(Bytes(fbb)).drop, DropReason::kMalformed) << "no rotations";
  }
}

TEST(WireInspect, NestedMissingRequiredFieldIsMalformed) {
  {  // An announcement without its skeleton.
    flatbuffers::FlatBufferBuilder fbb;
    const auto stream = fbb.CreateString("s");
    fb::SkeletonAnnouncementBuilder a(fbb);
    a.add_stream(stream);
    fbb.Finish(flatbuffers::Offset<fb::SkeletonAnnouncement>(fbb.EndTable(a.start_)),
               fb::SkeletonAnnouncementIdentifier());
    EXPECT_EQ(Inspect(Bytes(fbb)).drop, DropReason::kMalformed) << "no skeleton";
  }
  {  // A skeleton without joints, inline in a subscription.
    flatbuffers::FlatBufferBuilder fbb;
    const auto stream = fbb.CreateString("s");
    fb::SkeletonBuilder sk(fbb);
    const auto skeleton = flatbuffers::Offset<fb::Skeleton>(fbb.EndTable(sk.start_));
    fbb.Finish(fb::CreateSubscription(fbb, fb::SubscriptionAction::Subscribe, stream, 0, 0, skeleton),
               fb::SubscriptionIdentifier());
    EXPECT_EQ(Inspect(Bytes(fbb)).drop, DropReason::kMalformed) << "no joints";
  }
  {  // A joint without a name.
    flatbuffers::FlatBufferBuilder fbb;
    const auto stream = fbb.CreateString("s");
    fb::JointBuilder j(fbb);
    j.add_parent(-1);
    std::vector<flatbuffers::Offset<fb::Joint>> joints = {flatbuffers::Offset<fb::Joint>(fbb.EndTable(j.start_))};
    const auto skeleton = fb::CreateSkeleton(fbb, 0, fbb.CreateVector(joints));
    fbb.Finish(fb::CreateSkeletonAnnouncement(fbb, stream, 1, skeleton), fb::SkeletonAnnouncementIdentifier());
    EXPECT_EQ(Inspect(Bytes(fbb)).drop, DropReason::kMalformed) << "joint without a name";
  }
}

Buffer StatsWithRepeatedDrop(size_t entries) {
  // Every element of the vector points at the same table: legal FlatBuffers (a DAG), small on the
  // wire, and each element costs the verifier a table.
  flatbuffers::FlatBufferBuilder fbb;
  const auto drop = fb::CreateDropCount(fbb, 0, 1);
  const std::vector<flatbuffers::Offset<fb::DropCount>> drops(entries, drop);
  const auto vector = fbb.CreateVector(drops);
  fbb.Finish(fb::CreateStats(fbb, 1, 0, 0, 0, 0, 0, vector), fb::StatsIdentifier());
  return Copy(fbb);
}

TEST(WireInspect, TableBudgetStopsCraftedFanOut) {
  const Buffer within = StatsWithRepeatedDrop(4000);
  EXPECT_EQ(InspectBytes(within).drop, DropReason::kNone);
  const Buffer over = StatsWithRepeatedDrop(15000);
  ASSERT_LE(over.size(), kMaxDatagram);
  const Inspection in = InspectBytes(over);
  EXPECT_EQ(in.kind, MessageKind::kStats);
  EXPECT_EQ(in.drop, DropReason::kMalformed);
  // FlatBuffers' default budget (a million tables) would have let it through.
  EXPECT_TRUE(GeneratedVerifierAccepts(std::span<const uint8_t>(over.data(), over.size()), MessageKind::kStats));
}

TEST(WireInspect, LargestAnnouncementFitsTheBudget) {
  // kMaxJoints joints with short names fit one datagram and stay within the verifier's table budget.
  SkeletonBuilder sb("big");
  sb.Add("j0", "", Vec3(0.0f));
  for (size_t i = 1; i < kMaxJoints; ++i) sb.Add("j" + std::to_string(i), "j" + std::to_string(i - 1), Vec3(0, 1, 0));
  Result<Skeleton> s = sb.Build();
  ASSERT_TRUE(s.ok()) << s.message();
  flatbuffers::FlatBufferBuilder fbb;
  BuildSkeletonAnnouncement(fbb, "big", 1, *s);
  ASSERT_LE(fbb.GetSize(), kMaxDatagram);
  ASSERT_EQ(Inspect(Bytes(fbb)).drop, DropReason::kNone);
  Result<Skeleton> read = ReadSkeleton(*fb::GetSkeletonAnnouncement(fbb.GetBufferPointer())->skeleton(), "big");
  ASSERT_TRUE(read.ok()) << read.message();
  EXPECT_EQ(read->size(), kMaxJoints);
}

// --- Inspect: random input --------------------------------------------------------------------------

TEST(WireInspect, RandomBytesNeverCrash) {
  std::mt19937 rng(20240611);
  std::uniform_int_distribution<int> byte(0, 255);
  const std::vector<Sample> samples = AllSamples();
  size_t reached_verifier = 0;
  for (int round = 0; round < 20000; ++round) {
    const size_t size = round % 100 == 0 ? std::uniform_int_distribution<size_t>(0, kMaxDatagram + 16)(rng)
                                         : std::uniform_int_distribution<size_t>(0, 600)(rng);
    Buffer bytes(size);
    for (uint8_t& b : bytes) b = static_cast<uint8_t>(byte(rng));
    // Most rounds carry one of our identifiers and a plausible root offset, so the verifier sees them.
    if (size >= 8 && round % 4 != 0) {
      std::memcpy(bytes.data() + 4, IdentifierOf(samples[round % samples.size()].kind), 4);
      PatchU32(bytes, 0, static_cast<uint32_t>(std::uniform_int_distribution<size_t>(8, size)(rng) & ~size_t{3}));
    }
    const Guarded g(std::span<const uint8_t>(bytes.data(), bytes.size()));
    const Inspection in = Inspect(g.span());
    ExpectConsistent(g.span(), in);
    if (in.kind != MessageKind::kUnknown) ++reached_verifier;
    if (::testing::Test::HasFailure()) FAIL() << "round " << round;
  }
  EXPECT_GT(reached_verifier, 10000u);
}

TEST(WireInspect, MutatedMessagesNeverCrash) {
  // Flipping bytes of real messages reaches much deeper into the verifier than random bytes do, and
  // whatever it still accepts must be readable by every reader.
  std::mt19937 rng(7);
  size_t accepted = 0, rejected = 0;
  for (const Sample& s : AllSamples()) {
    SCOPED_TRACE(s.name);
    for (int round = 0; round < 4000; ++round) {
      Buffer bytes = s.bytes;
      const int flips = std::uniform_int_distribution<int>(1, 4)(rng);
      for (int k = 0; k < flips; ++k) {
        // Leave the identifier alone, so the mutation tests the verifier rather than identification.
        size_t at = std::uniform_int_distribution<size_t>(0, bytes.size() - 1)(rng);
        if (at >= 4 && at < 8) at = 0;
        bytes[at] = static_cast<uint8_t>(std::uniform_int_distribution<int>(0, 255)(rng));
      }
      const Guarded g(std::span<const uint8_t>(bytes.data(), bytes.size()));
      const Inspection in = Inspect(g.span());
      ExpectConsistent(g.span(), in);
      EXPECT_EQ(in.kind, s.kind);
      (in.drop == DropReason::kNone ? accepted : rejected) += 1;
      if (::testing::Test::HasFailure()) FAIL() << "round " << round;
    }
  }
  EXPECT_GT(accepted, 0u);
  EXPECT_GT(rejected, 0u);
}

}  // namespace
}  // namespace animera::native
