// SPDX-License-Identifier: MIT
//
// The mocopi decoder: the public sample packets (a definition and a frame the app sent), our emulator's
// packets, every drop reason, restarts and several senders.
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "emulators/mocopi.h"
#include "protocols/mocopi/decoder.h"
#include "recording_sink.h"
#include "rig/mocopi_skeleton.h"
#include "test_support.h"

namespace animera {
namespace {

using test::RecordingSink;

std::vector<uint8_t> Sample(const std::string& name) {
  std::ifstream in(test::TestData("mocopi/" + name), std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void Feed(mocopi::Decoder& decoder, RecordingSink& sink, std::vector<uint8_t> bytes, uint16_t port = 50000,
          uint64_t now_ns = 1'000'000, uint32_t host = 0) {
  net::Endpoint from = net::Endpoint::LoopbackV4(port);
  if (host != 0) from = net::Endpoint::Parse("10.0.0." + std::to_string(host), port).value();
  Datagram d{bytes, from, now_ns, false, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}

// Where the value of the first field named `name` starts (after its 8-byte header).
size_t ValueAt(const std::vector<uint8_t>& bytes, const char* name) {
  for (size_t i = 4; i + 4 <= bytes.size(); ++i) {
    if (std::memcmp(bytes.data() + i, name, 4) == 0) return i + 4;
  }
  ADD_FAILURE() << "no field " << name;
  return 0;
}

Quat Normalize(Quat q) { return FromGlm(glm::normalize(ToGlm(q))); }

struct Emulated {
  std::unique_ptr<emulators::Emulator> emulator = emulators::MakeMocopi(MocopiSkeleton(), {}).value();
  emulators::Datagrams out;
  std::vector<uint8_t> Definition() {
    out.Clear();
    emulator->Describe(out);
    return {out[0].begin(), out[0].end()};
  }
  std::vector<uint8_t> Frame(uint64_t index, const std::vector<Quat>& rotations, Vec3 root) {
    out.Clear();
    emulator->Encode({rotations, root, index, index * 16'666'667}, out);
    return {out[0].begin(), out[0].end()};
  }
};

TEST(Mocopi, ThePublicSamplesDecodeToTheBuiltInSkeletonAndATPose) {
  const std::vector<uint8_t> skdf = Sample("sample_skdf.bin"), fram = Sample("sample_fram.bin");
  ASSERT_EQ(skdf.size(), 1821u);
  ASSERT_EQ(fram.size(), 1591u);
  mocopi::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, skdf);
  Feed(decoder, sink, fram);
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.announcements.size(), 1u);
  EXPECT_EQ(sink.announcements[0].stream, "mocopi:127.0.0.1");
  const Skeleton& got = sink.skeletons[0];
  const Skeleton& want = MocopiSkeleton();
  ASSERT_EQ(got.size(), 27u);
  EXPECT_EQ(got.axes(), kMocopiAxes);
  for (size_t j = 0; j < want.size(); ++j) {
    EXPECT_EQ(got[j].name, want[j].name);
    EXPECT_EQ(got[j].parent, want[j].parent) << got[j].name;
    // The built-in table rounds the sample's offsets to 0.1 mm (0.09 mm at most in length); its rest rotations (written w = -1) are identity.
    EXPECT_LT(glm::length(got[j].offset - want[j].offset), 1e-4f) << got[j].name;
    EXPECT_LT(AngleBetween(got[j].rest_rotation, kIdentityQuat), 1e-6) << got[j].name;
  }
  ASSERT_EQ(sink.poses.size(), 1u);
  const RecordingSink::Pose& pose = sink.poses[0];
  EXPECT_EQ(pose.sequence, 1u);
  EXPECT_EQ(pose.session, sink.announcements[0].session);
  EXPECT_NEAR(pose.root.y, 0.9329, 1e-4);
  EXPECT_EQ(pose.capture_time_ns / 1'000'000, 1703810998551u);  // the sample's uttm, 1703810998.551346 s
  for (const Quat& q : pose.rotations) EXPECT_LT(AngleBetween(q, kIdentityQuat), 1e-6);
}

TEST(Mocopi, EmulatedFramesCarryTheirRotationsExactly) {
  Emulated app;
  mocopi::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, app.Definition());
  ASSERT_EQ(sink.skeletons.size(), 1u);
  EXPECT_EQ(sink.skeletons[0], MocopiSkeleton());
  std::vector<Quat> rotations(kMocopiBones);
  for (size_t j = 0; j < rotations.size(); ++j) rotations[j] = Normalize(Quat{0.1f * static_cast<float>(j), 0.2f, -0.3f, 1.0f});
  Feed(decoder, sink, app.Frame(41, rotations, Vec3(0.5f, 0.9f, -2.0f)));
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_EQ(sink.poses[0].sequence, 42u);
  EXPECT_EQ(sink.poses[0].rotations, rotations);
  EXPECT_EQ(sink.poses[0].root, Vec3(0.5f, 0.9f, -2.0f));
  // Definitions repeat every few seconds: the same fingerprint, so the engine reads nothing again.
  Feed(decoder, sink, app.Definition());
  ASSERT_EQ(sink.announcements.size(), 2u);
  EXPECT_EQ(sink.announcements[1].fingerprint, sink.announcements[0].fingerprint);
  EXPECT_EQ(sink.announcements[1].session, sink.announcements[0].session);
}

TEST(Mocopi, AnAbsurdUnixTimeIsNoCaptureTime) {
  Emulated app;
  mocopi::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, app.Definition());
  for (double t : {1e300, -5.0, std::numeric_limits<double>::quiet_NaN(), 1.7e9}) {
    std::vector<uint8_t> frame = app.Frame(0, std::vector<Quat>(kMocopiBones, kIdentityQuat), Vec3(0.0f));
    std::memcpy(frame.data() + ValueAt(frame, "uttm"), &t, 8);
    Feed(decoder, sink, frame);
  }
  ASSERT_EQ(sink.poses.size(), 4u);
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(sink.poses[i].capture_time_ns, 0u);
  EXPECT_EQ(sink.poses[3].capture_time_ns, 1'700'000'000'000'000'000u);
}

TEST(Mocopi, DecodingAFrameAllocatesNothing) {
  Emulated app;
  mocopi::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, app.Definition());
  std::vector<uint8_t> frame = app.Frame(0, std::vector<Quat>(kMocopiBones, kIdentityQuat), Vec3(0.0f, 1.0f, 0.0f));
  struct CountingSink final : IngressSink {
    uint64_t poses = 0;
    void OnPose(SourcePose&, const Datagram&) override { ++poses; }
    void OnSkeleton(const SkeletonAnnouncement&, const Datagram&) override {}
    void OnControl(const ControlRequest&, const Datagram&) override {}
    void OnDrop(DropReason) override {}
  } counting;
  Datagram d{frame, net::Endpoint::LoopbackV4(50000), 2'000'000, false, 0};
  const uint64_t before = test::Allocations();
  for (uint32_t n = 1; n <= 100; ++n) {
    std::memcpy(frame.data() + ValueAt(frame, "fnum"), &n, 4);
    decoder.Decode(d, counting);
  }
  EXPECT_EQ(test::Allocations(), before);
  EXPECT_EQ(counting.poses, 100u);
}

TEST(Mocopi, EachKindOfBadPacketIsDroppedWithItsReason) {
  Emulated app;
  const std::vector<uint8_t> definition = app.Definition();
  const std::vector<uint8_t> frame = app.Frame(0, std::vector<Quat>(kMocopiBones, kIdentityQuat), Vec3(0.0f, 1.0f, 0.0f));
  const auto drop = [&](std::vector<uint8_t> bytes, bool defined = true) {
    mocopi::Decoder decoder;
    RecordingSink sink;
    if (defined) Feed(decoder, sink, definition);
    const size_t announced = sink.announcements.size();
    Feed(decoder, sink, std::move(bytes));
    EXPECT_TRUE(sink.poses.empty());
    EXPECT_EQ(sink.announcements.size(), announced);
    EXPECT_EQ(sink.total_drops(), 1u);
    for (size_t r = 0; r < sink.drops.size(); ++r) {
      if (sink.drops[r] > 0) return static_cast<DropReason>(r);
    }
    return DropReason::kNone;
  };
  EXPECT_EQ(drop({}), DropReason::kEmpty);
  EXPECT_EQ(drop({'/', 'V', 'M', 'C', 0, 0, 0, 0}), DropReason::kMocopiNotMocopi);
  EXPECT_EQ(drop(frame, false), DropReason::kUnknownStream);
  // Cut anywhere after the head's name: a field runs past the end.
  for (size_t cut : {size_t{10}, size_t{60}, frame.size() / 2, frame.size() - 1}) {
    EXPECT_EQ(drop(std::vector<uint8_t>(frame.begin(), frame.begin() + static_cast<long>(cut))), DropReason::kMocopiTruncated)
        << "cut at " << cut;
  }
  std::vector<uint8_t> version = frame;
  version[ValueAt(version, "vrsn")] = 2;
  EXPECT_EQ(drop(version), DropReason::kMocopiVersion);
  std::vector<uint8_t> type = frame;
  type[ValueAt(type, "ftyp")] = 'S';
  EXPECT_EQ(drop(type), DropReason::kMocopiNotMocopi);
  std::vector<uint8_t> nan = frame;
  const float not_a_number = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan.data() + ValueAt(nan, "tran") + 5 * 4, &not_a_number, 4);  // the root's y
  EXPECT_EQ(drop(nan), DropReason::kNonFinite);
  // The second bone's id made the first's: one bone twice, another missing.
  std::vector<uint8_t> repeated = frame;
  const size_t next_bnid = ValueAt(repeated, "bnid") + 2 + 36 + 8 + 8;  // past the id, tran, the next btdt's and bnid's headers
  ASSERT_EQ(std::memcmp(repeated.data() + next_bnid - 4, "bnid", 4), 0);
  repeated[next_bnid] = 0;
  EXPECT_EQ(drop(repeated), DropReason::kMocopiBones);
  // One bone fewer: a shorter btrs with the last btdt cut out.
  Emulated small;
  std::vector<uint8_t> fewer = small.Frame(0, std::vector<Quat>(kMocopiBones, kIdentityQuat), Vec3(0.0f));
  constexpr uint32_t kBtdt = 8 + 10 + 36;
  fewer.resize(fewer.size() - kBtdt);
  for (const char* name : {"fram", "btrs"}) {
    const size_t length_at = ValueAt(fewer, name) - 8;
    uint32_t length = 0;
    std::memcpy(&length, fewer.data() + length_at, 4);
    length -= kBtdt;
    std::memcpy(fewer.data() + length_at, &length, 4);
  }
  EXPECT_EQ(drop(fewer), DropReason::kJointCountMismatch);
  mocopi::Decoder decoder;
  RecordingSink sink;
  std::vector<uint8_t> big = frame;
  Datagram d{big, net::Endpoint::LoopbackV4(50000), 1, true, 0};
  decoder.Decode(d, sink);
  EXPECT_EQ(sink.dropped(DropReason::kTooLarge), 1u);
}

TEST(Mocopi, ARestartedAppIsANewSessionOfTheSameStream) {
  Emulated app;
  mocopi::Decoder decoder;
  RecordingSink sink;
  const std::vector<Quat> pose(kMocopiBones, kIdentityQuat);
  Feed(decoder, sink, app.Definition());
  Feed(decoder, sink, app.Frame(9, pose, Vec3(0.0f)));
  Feed(decoder, sink, app.Frame(10, pose, Vec3(0.0f)));
  // The frame number goes back: the app counts again.
  Feed(decoder, sink, app.Frame(0, pose, Vec3(0.0f)));
  // Another source port: the app's new socket.
  Feed(decoder, sink, app.Frame(1, pose, Vec3(0.0f)), 50001);
  ASSERT_EQ(sink.poses.size(), 4u);
  EXPECT_EQ(sink.poses[0].session, sink.poses[1].session);
  EXPECT_NE(sink.poses[2].session, sink.poses[1].session);
  EXPECT_NE(sink.poses[3].session, sink.poses[2].session);
  for (const auto& p : sink.poses) EXPECT_EQ(p.stream, "mocopi:127.0.0.1");
  // A definition that differs (another performer's proportions) is announced with a new fingerprint.
  Skeleton taller = [] {
    SkeletonBuilder b("mocopi");
    b.SetAxes(kMocopiAxes);
    for (const Joint& j : MocopiSkeleton().joints()) b.Add(j.name, j.parent < 0 ? "" : MocopiSkeleton()[j.parent].name, j.offset * 1.1f);
    return b.Build().value();
  }();
  emulators::Datagrams out;
  emulators::MakeMocopi(taller, {}).value()->Describe(out);
  Feed(decoder, sink, std::vector<uint8_t>(out[0].begin(), out[0].end()), 50001);
  ASSERT_EQ(sink.announcements.size(), 2u);
  EXPECT_NE(sink.announcements[1].fingerprint, sink.announcements[0].fingerprint);
  EXPECT_NEAR(sink.skeletons[1][0].offset.y, 0.9329f * 1.1f, 1e-5);
}

TEST(Mocopi, SendersAreBoundedAndASilentOneMakesRoom) {
  Emulated app;
  mocopi::DecoderOptions options;
  options.max_senders = 2;
  options.sender_timeout_ns = 1'000'000'000;
  mocopi::Decoder decoder(options);
  RecordingSink sink;
  Feed(decoder, sink, app.Definition(), 50000, 1'000, 1);
  Feed(decoder, sink, app.Definition(), 50000, 1'000, 2);
  Feed(decoder, sink, app.Definition(), 50000, 1'000, 3);
  EXPECT_EQ(sink.dropped(DropReason::kSourceSenders), 1u);
  EXPECT_EQ(sink.announcements.size(), 2u);
  // Host 1 goes on; host 2 falls silent past the timeout and host 3 takes its place.
  Feed(decoder, sink, app.Definition(), 50000, 1'500'000'000, 1);
  Feed(decoder, sink, app.Definition(), 50000, 1'600'000'000, 3);
  ASSERT_EQ(sink.announcements.size(), 4u);
  EXPECT_EQ(sink.announcements[3].stream, "mocopi:10.0.0.3");
  EXPECT_NE(decoder.Summary().find("mocopi sender 10.0.0.3: stream mocopi:10.0.0.3"), std::string::npos) << decoder.Summary();
}

}  // namespace
}  // namespace animera
