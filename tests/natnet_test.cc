// SPDX-License-Identifier: MIT
//
// The NatNet decoder: the public NatNet 3.0 samples (python_natnet's), our emulator's messages in every
// version it streams, messages built by hand here (a third writer, apart from both), every drop reason,
// restarts, actors leaving and coming back, two at once, and the client's conversation with invented times.
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <tuple>
#include <utility>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "emulators/natnet.h"
#include "protocols/natnet/decoder.h"
#include "protocols/natnet/messages.h"
#include "protocols/registry/listeners.h"
#include "recording_sink.h"
#include "rig/natnet_skeleton.h"
#include "server/config.h"
#include "test_support.h"

namespace animera {
namespace {

using test::RecordingSink;
using Settings = std::vector<std::pair<std::string, std::string>>;

std::vector<uint8_t> Sample(const std::string& name) {
  std::ifstream in(test::TestData("natnet/" + name), std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

const net::Endpoint kMotive = net::Endpoint::Parse("10.0.0.9:1511").value();

void Feed(natnet::Decoder& decoder, RecordingSink& sink, std::vector<uint8_t> bytes, uint64_t now_ns = 1'000'000,
          net::Endpoint from = kMotive) {
  Datagram d{bytes, from, now_ns, false, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}

DropReason OnlyDrop(const RecordingSink& sink) {
  DropReason found = DropReason::kNone;
  for (size_t r = 0; r < sink.drops.size(); ++r) {
    if (sink.drops[r] > 0) found = static_cast<DropReason>(r);
  }
  EXPECT_EQ(sink.total_drops(), 1u);
  return found;
}

Quat Normalize(Quat q) { return FromGlm(glm::normalize(ToGlm(q))); }

// --- NatNet messages by hand: NatNet 3.0, or 4.2 (byte sizes, rest rotations) ------------------------

class Message {
 public:
  explicit Message(uint16_t id) { Put(id), Put<uint16_t>(0); }
  template <typename T>
  Message& Put(T v) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof v);
    return *this;
  }
  Message& Text(const std::string& s) {
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0);
    return *this;
  }
  Message& V3(Vec3 v) { return Put(v.x).Put(v.y).Put(v.z); }
  Message& Q(Quat q) { return Put(q.x).Put(q.y).Put(q.z).Put(q.w); }
  size_t size() const { return bytes_.size(); }
  void PatchI32(size_t at, int32_t v) { std::memcpy(bytes_.data() + at, &v, 4); }
  std::vector<uint8_t> Done() {
    const uint16_t n = static_cast<uint16_t>(bytes_.size() - 4);
    std::memcpy(bytes_.data() + 2, &n, 2);
    return bytes_;
  }

 private:
  std::vector<uint8_t> bytes_;
};

struct HandBone {
  std::string name;
  int32_t id, parent;
  Vec3 offset{0.0f};
  Quat rest = kIdentityQuat;
};
struct HandSkeleton {
  std::string name;
  int32_t id;
  std::vector<HandBone> bones;
};

// The built-in character as a hand-written description.
HandSkeleton Builtin(const std::string& name, int32_t id) {
  HandSkeleton s{name, id, {}};
  const Skeleton& k = NatNetSkeleton();
  for (size_t j = 0; j < k.size(); ++j) s.bones.push_back({k[j].name, static_cast<int32_t>(j + 1), k[j].parent + 1, k[j].offset});
  return s;
}

std::vector<uint8_t> Definitions(const std::vector<HandSkeleton>& skeletons, bool v42 = false,
                                 const std::vector<HandBone>& rigid_bodies = {}) {
  Message m(5);
  m.Put(static_cast<int32_t>(skeletons.size() + rigid_bodies.size()));
  const auto bone = [&](const HandBone& b) {
    m.Text(b.name).Put(b.id).Put(b.parent).V3(b.offset);
    if (v42) m.Q(b.rest);
    m.Put<int32_t>(0);  // markers
  };
  for (const HandBone& rb : rigid_bodies) {
    m.Put<int32_t>(1);
    const size_t at = m.size();
    if (v42) m.Put<int32_t>(0);
    bone(rb);
    if (v42) m.PatchI32(at, static_cast<int32_t>(m.size() - at - 4));
  }
  for (const HandSkeleton& s : skeletons) {
    m.Put<int32_t>(2);
    const size_t at = m.size();
    if (v42) m.Put<int32_t>(0);
    m.Text(s.name).Put(s.id).Put(static_cast<int32_t>(s.bones.size()));
    for (const HandBone& b : s.bones) bone(b);
    if (v42) m.PatchI32(at, static_cast<int32_t>(m.size() - at - 4));
  }
  return m.Done();
}

struct HandRecord {
  int32_t id;
  Vec3 position{0.0f};
  Quat rotation = kIdentityQuat;
  bool tracked = true;
};
struct HandPose {
  int32_t skeleton;
  std::vector<HandRecord> bones;
};

// A NatNet 3.0 frame.
std::vector<uint8_t> Frame(int32_t number, const std::vector<HandPose>& skeletons, const std::vector<HandRecord>& bodies = {},
                           uint16_t params = 0) {
  Message m(7);
  const auto record = [&](const HandRecord& r) { m.Put(r.id).V3(r.position).Q(r.rotation).Put(0.0f).Put<int16_t>(r.tracked ? 1 : 0); };
  m.Put(number).Put<int32_t>(0).Put<int32_t>(0);  // no marker sets, no legacy markers
  m.Put(static_cast<int32_t>(bodies.size()));
  for (const HandRecord& r : bodies) record(r);
  m.Put(static_cast<int32_t>(skeletons.size()));
  for (const HandPose& s : skeletons) {
    m.Put(s.skeleton).Put(static_cast<int32_t>(s.bones.size()));
    for (const HandRecord& r : s.bones) record(r);
  }
  m.Put<int32_t>(0).Put<int32_t>(0).Put<int32_t>(0);  // labeled markers, force plates, devices
  m.Put<uint32_t>(0).Put<uint32_t>(0).Put(1.5 + number / 120.0).Put<uint64_t>(1).Put<uint64_t>(2).Put<uint64_t>(3);
  m.Put(params).Put<int32_t>(0);
  return m.Done();
}

// The built-in skeleton posed: every bone in local coordinates, rotated about Y by its index.
HandPose Posed(int32_t skeleton, float angle = 0.1f) {
  HandPose p{skeleton, {}};
  const Skeleton& k = NatNetSkeleton();
  for (size_t j = 0; j < k.size(); ++j) {
    const float a = angle * static_cast<float>(j);
    p.bones.push_back({(skeleton << 16) | static_cast<int32_t>(j + 1), j == 0 ? Vec3(0.1f, 0.9f, -0.2f) : k[j].offset,
                       Quat{0.0f, std::sin(a / 2), 0.0f, std::cos(a / 2)}});
  }
  return p;
}

natnet::Decoder PassiveV3() {
  natnet::DecoderOptions options;
  options.version = natnet::Version{3, 0};
  return natnet::Decoder(options);
}

// --- The public samples -------------------------------------------------------------------------------

TEST(NatNet, ThePublicSamplesDecodeToARigidBodyStream) {
  const std::vector<uint8_t> info = Sample("serverinfo_packet_v3.bin"), definitions = Sample("modeldef_packet_v3.bin"),
                             frame = Sample("mocapframe_packet_v3.bin");
  ASSERT_EQ(info.size(), 283u);
  ASSERT_EQ(definitions.size(), 249u);
  ASSERT_EQ(frame.size(), 336u);
  natnet::Decoder decoder;  // passive: the server info says NatNet 3.0
  RecordingSink sink;
  Feed(decoder, sink, info);
  EXPECT_EQ(sink.total_drops(), 0u);
  EXPECT_NE(decoder.Summary().find("natnet server 10.0.0.9: Motive 2.1.0.0, multicast, NatNet 3.0"), std::string::npos)
      << decoder.Summary();
  Feed(decoder, sink, definitions);
  Feed(decoder, sink, frame);
  EXPECT_EQ(sink.total_drops(), 0u);
  // One rigid body, RaceQuad (id 2); the two marker sets are skipped.
  ASSERT_EQ(sink.announcements.size(), 1u);
  EXPECT_EQ(sink.announcements[0].stream, "natnet:RaceQuad");
  const Skeleton& body = sink.skeletons[0];
  ASSERT_EQ(body.size(), 1u);
  EXPECT_EQ(body[0].name, "RaceQuad");
  EXPECT_EQ(body[0].offset, Vec3(0.0f));
  EXPECT_EQ(body[0].rest_rotation, kIdentityQuat);
  EXPECT_EQ(body.axes(), kNatNetAxes);
  // Frame 162734: the values python_natnet's test checks (its SampleClient-verified ones).
  ASSERT_EQ(sink.poses.size(), 1u);
  const RecordingSink::Pose& pose = sink.poses[0];
  EXPECT_EQ(pose.stream, "natnet:RaceQuad");
  EXPECT_EQ(pose.sequence, 162734u);
  EXPECT_EQ(pose.session, sink.announcements[0].session);
  ASSERT_EQ(pose.rotations.size(), 1u);
  EXPECT_EQ(pose.rotations[0], (Quat{-0.05459423363208771f, 0.509948194026947f, 0.04370357096195221f, -0.8573576807975769f}));
  EXPECT_EQ(pose.root, Vec3(0.17444664239883423f, 1.4471313953399658f, -0.7343040108680725f));
  EXPECT_EQ(pose.capture_time_ns, 1356116666666u);  // timestamp 1356.1166666666666 s
  EXPECT_NE(decoder.Summary().find("natnet rigid body 2: stream natnet:RaceQuad, 1 joint, 1 frames, global coordinates"),
            std::string::npos)
      << decoder.Summary();
}

TEST(NatNet, AFramesTimecodeIsTheSdksPackedSmpteLabel) {
  const std::vector<uint8_t> info = Sample("serverinfo_packet_v3.bin"), definitions = Sample("modeldef_packet_v3.bin"),
                             frame = Sample("mocapframe_packet_v3.bin");
  const auto decoded = [&](const std::vector<uint8_t>& bytes) {
    natnet::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, info);
    Feed(decoder, sink, definitions);
    Feed(decoder, sink, bytes);
    EXPECT_EQ(sink.total_drops(), 0u);
    EXPECT_EQ(sink.poses.size(), 1u);
    return sink.poses.empty() ? timing::SourceTimecode{} : sink.poses[0].timecode;
  };
  // The public frame was captured without a timecode generator: its timecode is 0, none.
  EXPECT_EQ(decoded(frame).kind, timing::SourceTimecode::Kind::kNone);
  // The same frame with 10:20:30:05 and subframe 1 where NatNet 3.0 puts them: the suffix's first two
  // u32s, 46 bytes before the end (then the f64 timestamp, three u64 times, the i16 params, the i32 tag).
  std::vector<uint8_t> coded = frame;
  const size_t at = coded.size() - 46;
  const uint8_t timecode[8] = {0x05, 0x1e, 0x14, 0x0a, 0x01, 0x00, 0x00, 0x00};
  ASSERT_EQ(std::vector<uint8_t>(coded.begin() + static_cast<ptrdiff_t>(at), coded.begin() + static_cast<ptrdiff_t>(at) + 8), std::vector<uint8_t>(8, 0));
  std::copy(std::begin(timecode), std::end(timecode), coded.begin() + static_cast<ptrdiff_t>(at));
  const timing::SourceTimecode t = decoded(coded);
  ASSERT_EQ(t.kind, timing::SourceTimecode::Kind::kFields);
  EXPECT_EQ(t.fields, (timing::Timecode{10, 20, 30, 5, {}})) << "Motive says no rate";
}

TEST(NatNet, ThePublicOccludedFrameDecodesWithItsRigidBodysDefinition) {
  // python_natnet kept no definitions for it; its test makes up FakeTree, id 7, as we do here.
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  Feed(decoder, sink, Definitions({}, false, {{"FakeTree", 7, -1}}));
  Feed(decoder, sink, Sample("mocapframe_packet_occluded_v3.bin"));
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_EQ(sink.poses[0].stream, "natnet:FakeTree");
  EXPECT_EQ(sink.poses[0].sequence, 269007u);
  EXPECT_EQ(sink.poses[0].root, Vec3(-0.15413156151771545f, 0.28294479846954346f, 0.4706643223762512f));
  EXPECT_EQ(sink.poses[0].rotations[0],
            (Quat{-0.0003339288814458996f, -0.0001482127554481849f, 0.005248575937002897f, -0.9999861717224121f}));
  EXPECT_EQ(sink.poses[0].capture_time_ns, 8966900000000u);
}

TEST(NatNet, AClientsConnectIsIgnoredAndOursIsTheSdksShape) {
  natnet::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, Sample("connect_packet_v3.bin"));
  EXPECT_EQ(OnlyDrop(sink), DropReason::kNatNetIgnored);
  // Ours: NatNet SDK 4.3 PacketClient's, a zeroed sender and connection options, 273 bytes of payload.
  const std::span<const uint8_t> connect = natnet::ConnectRequest();
  ASSERT_EQ(connect.size(), 4u + 273u);
  EXPECT_EQ(connect[0] | connect[1] << 8, 0);
  EXPECT_EQ(connect[2] | connect[3] << 8, 273);
  for (size_t i = 4; i < connect.size(); ++i) EXPECT_EQ(connect[i], 0) << i;
  EXPECT_EQ(std::vector<uint8_t>(natnet::ModelDefinitionsRequest().begin(), natnet::ModelDefinitionsRequest().end()),
            (std::vector<uint8_t>{4, 0, 0, 0}));
  EXPECT_EQ(std::vector<uint8_t>(natnet::KeepAlive().begin(), natnet::KeepAlive().end()), (std::vector<uint8_t>{10, 0, 0, 0}));
}

// --- The emulator, in every version and both coordinate settings ---------------------------------------

struct Played {
  emulators::NatNetOptions options;
  std::unique_ptr<emulators::Emulator> motive;
  emulators::Datagrams out;
  explicit Played(emulators::NatNetOptions o = {}, std::string name = "Performer", uint32_t id = 3)
      : options(o), motive(emulators::MakeNatNet(NatNetSkeleton(), {name, id}, o).value()) {}
  std::vector<uint8_t> Definitions() {
    out.Clear();
    motive->Describe(out);
    return {out[0].begin(), out[0].end()};
  }
  std::vector<uint8_t> Frame(uint64_t index, const std::vector<Quat>& rotations, Vec3 root) {
    out.Clear();
    motive->Encode({rotations, root, index, index * 8'333'333}, out);
    return {out[0].begin(), out[0].end()};
  }
  std::vector<uint8_t> Answer(std::vector<uint8_t> request) {
    out.Clear();
    motive->Answer(request, out);
    return out.size() == 0 ? std::vector<uint8_t>{} : std::vector<uint8_t>(out[0].begin(), out[0].end());
  }
};

std::vector<Quat> SomePose(float phase) {
  std::vector<Quat> r(kNatNetBones);
  for (size_t j = 0; j < r.size(); ++j) {
    const float f = static_cast<float>(j) + phase;
    r[j] = Normalize(Quat{0.3f * std::sin(f), 0.2f * std::cos(1.3f * f), 0.1f * std::sin(0.7f * f), 1.0f});
  }
  return r;
}

TEST(NatNet, EveryEmulatedVersionAnnouncesTheBuiltInCharacterAndCarriesItsPose) {
  const std::vector<natnet::Version> versions{{2, 1}, {2, 6}, {2, 7}, {2, 9}, {2, 11}, {3, 0}, {4, 0}, {4, 1}, {4, 2}};
  for (const natnet::Version v : versions) {
    for (const bool local : {false, true}) {
      SCOPED_TRACE(std::to_string(v.major) + "." + std::to_string(v.minor) + (local ? " local" : " global"));
      Played motive({v.major, v.minor, local});
      natnet::DecoderOptions options;
      options.version = v;
      natnet::Decoder decoder(options);
      RecordingSink sink;
      Feed(decoder, sink, motive.Definitions());
      ASSERT_EQ(sink.skeletons.size(), 1u);
      EXPECT_EQ(sink.skeletons[0], NatNetSkeleton());
      EXPECT_EQ(sink.announcements[0].stream, "natnet:Performer");
      const std::vector<Quat> pose = SomePose(static_cast<float>(v.minor));
      Feed(decoder, sink, motive.Frame(41, pose, Vec3(0.5f, 0.9f, -2.0f)));
      ASSERT_EQ(sink.poses.size(), 1u);
      EXPECT_EQ(sink.total_drops(), 0u);
      EXPECT_EQ(sink.poses[0].sequence, 41u);
      EXPECT_EQ(sink.poses[0].root, Vec3(0.5f, 0.9f, -2.0f));
      EXPECT_EQ(sink.poses[0].capture_time_ns / 1000, 41u * 8'333'333 / 1000);  // an f32 timestamp before 2.7
      for (size_t j = 0; j < pose.size(); ++j) {
        if (local) {
          EXPECT_EQ(sink.poses[0].rotations[j], pose[j]) << j;  // as sent
        } else {
          EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[j], pose[j], 1e-5)) << j;  // through world rotations
        }
      }
      EXPECT_NE(decoder.Summary().find(local ? "local coordinates" : "global coordinates"), std::string::npos) << decoder.Summary();
    }
  }
}

TEST(NatNet, TheEmulatorAnswersAClientAsMotiveDoes) {
  Played motive;
  const std::vector<uint8_t> info = motive.Answer(std::vector<uint8_t>(natnet::ConnectRequest().begin(), natnet::ConnectRequest().end()));
  natnet::ServerInfo parsed;
  ASSERT_GE(info.size(), 4u);
  EXPECT_EQ(info[0], 1);  // NAT_SERVERINFO
  ASSERT_TRUE(natnet::ParseServerInfo(std::span<const uint8_t>(info).subspan(4), parsed));
  EXPECT_EQ(info.size(), 4u + 279u);
  EXPECT_EQ(parsed.app_name(), "Motive");
  EXPECT_EQ(parsed.natnet, (natnet::Version{4, 2}));
  EXPECT_FALSE(parsed.multicast);
  EXPECT_EQ(motive.Answer({4, 0, 0, 0}), motive.Definitions());
  EXPECT_TRUE(motive.Answer({10, 0, 0, 0}).empty());     // a keep-alive needs no answer
  EXPECT_EQ(motive.Answer({2, 0, 1, 0, 0})[0], 100);    // NAT_UNRECOGNIZED_REQUEST
}

// --- Hot path -----------------------------------------------------------------------------------------

TEST(NatNet, DecodingAFrameAllocatesNothing) {
  Played motive;
  natnet::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, motive.Definitions());
  std::vector<uint8_t> frame = motive.Frame(0, SomePose(0.0f), Vec3(0.0f, 1.0f, 0.0f));
  struct CountingSink final : IngressSink {
    uint64_t poses = 0, drops = 0;
    void OnPose(SourcePose&, const Datagram&) override { ++poses; }
    void OnSkeleton(const SkeletonAnnouncement&, const Datagram&) override {}
    void OnControl(const ControlRequest&, const Datagram&) override {}
    void OnDrop(DropReason) override { ++drops; }
  } counting;
  Datagram d{frame, kMotive, 2'000'000, false, 0};
  std::array<OutgoingDatagram, kMaxOutgoing> outgoing;
  const uint64_t before = test::Allocations();
  for (int32_t n = 1; n <= 100; ++n) {
    std::memcpy(frame.data() + 4, &n, 4);  // the frame number
    decoder.Decode(d, counting);
    decoder.Outgoing(d.receive_ns, outgoing);
  }
  EXPECT_EQ(test::Allocations(), before);
  EXPECT_EQ(counting.poses, 100u);
  EXPECT_EQ(counting.drops, 0u);
}

// --- Drops --------------------------------------------------------------------------------------------

// What a decoder that has the built-in skeleton's 3.0 definitions (skeleton 1, "Actor") does with `bytes`.
DropReason DropOf(std::vector<uint8_t> bytes, bool defined = true) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  if (defined) Feed(decoder, sink, Definitions({Builtin("Actor", 1)}));
  EXPECT_EQ(sink.total_drops(), 0u);
  Feed(decoder, sink, std::move(bytes));
  EXPECT_TRUE(sink.poses.empty());
  return OnlyDrop(sink);
}

TEST(NatNet, EachKindOfBadMessageIsDroppedWithItsReason) {
  const std::vector<uint8_t> frame = Frame(5, {Posed(1)});
  {
    natnet::Decoder decoder = PassiveV3();
    RecordingSink sink;
    Feed(decoder, sink, Definitions({Builtin("Actor", 1)}));
    Feed(decoder, sink, frame);
    ASSERT_EQ(sink.poses.size(), 1u);  // the frame every case below breaks
    ASSERT_EQ(sink.total_drops(), 0u);
  }
  EXPECT_EQ(DropOf({}), DropReason::kEmpty);
  EXPECT_EQ(DropOf({7, 0}), DropReason::kNatNetNotNatNet);
  EXPECT_EQ(DropOf({55, 0, 0, 0}), DropReason::kNatNetNotNatNet);
  EXPECT_EQ(DropOf(Message(8).Text("hello").Done()), DropReason::kNatNetIgnored);    // NAT_MESSAGESTRING
  EXPECT_EQ(DropOf(Message(3).Put<int32_t>(0).Done()), DropReason::kNatNetIgnored);  // NAT_RESPONSE
  EXPECT_EQ(DropOf(Message(7).Put<int32_t>(1).Done()), DropReason::kNatNetLayout);  // a frame number and nothing more
  EXPECT_EQ(DropOf(frame, false), DropReason::kUnknownStream);
  // Cut anywhere: the header's payload size says more than there is.
  for (size_t cut : {size_t{5}, size_t{40}, frame.size() / 2, frame.size() - 1}) {
    EXPECT_EQ(DropOf(std::vector<uint8_t>(frame.begin(), frame.begin() + static_cast<long>(cut))), DropReason::kNatNetTruncated) << cut;
  }
  // Cut and the header made to agree: the sections run past the end. A byte more: they stop short of it.
  std::vector<uint8_t> shorter(frame.begin(), frame.end() - 10);
  shorter[2] = static_cast<uint8_t>(shorter.size() - 4);
  shorter[3] = static_cast<uint8_t>((shorter.size() - 4) >> 8);
  EXPECT_EQ(DropOf(shorter), DropReason::kNatNetLayout);
  std::vector<uint8_t> longer = frame;
  longer.push_back(0);
  EXPECT_EQ(DropOf(longer), DropReason::kNatNetLayout);
  const uint16_t size = static_cast<uint16_t>(longer.size() - 4);
  std::memcpy(longer.data() + 2, &size, 2);
  EXPECT_EQ(DropOf(longer), DropReason::kNatNetLayout);
  // Another version's layout: a 4.2 frame read as 3.0.
  Played v42;
  EXPECT_EQ(DropOf(v42.Frame(0, SomePose(0.0f), Vec3(0.0f))), DropReason::kNatNetLayout);
  {
    natnet::Decoder decoder;
    RecordingSink sink;
    Message info(1);
    for (int i = 0; i < 256; ++i) info.Put<uint8_t>(0);
    info.Put<uint32_t>(0x00000102).Put<uint8_t>(5).Put<uint8_t>(0).Put<uint16_t>(0);  // NatNet 5.0
    Feed(decoder, sink, info.Done());
    EXPECT_EQ(OnlyDrop(sink), DropReason::kNatNetVersion);
  }
  // Values.
  HandPose nan = Posed(1);
  nan.bones[4].rotation.x = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(DropOf(Frame(5, {nan})), DropReason::kNonFinite);
  HandPose far_root = Posed(1);
  far_root.bones[0].position.y = std::numeric_limits<float>::infinity();
  EXPECT_EQ(DropOf(Frame(5, {far_root})), DropReason::kNonFinite);
  HandPose long_rotation = Posed(1);
  long_rotation.bones[2].rotation.w = 2.0f;
  EXPECT_EQ(DropOf(Frame(5, {long_rotation})), DropReason::kNotNormalized);
  // Bones: one fewer, one unknown, one twice.
  HandPose fewer = Posed(1);
  fewer.bones.pop_back();
  EXPECT_EQ(DropOf(Frame(5, {fewer})), DropReason::kJointCountMismatch);
  HandPose unknown = Posed(1);
  unknown.bones[7].id = (1 << 16) | 99;
  EXPECT_EQ(DropOf(Frame(5, {unknown})), DropReason::kNatNetBones);
  HandPose twice = Posed(1);
  twice.bones[7].id = twice.bones[6].id;
  EXPECT_EQ(DropOf(Frame(5, {twice})), DropReason::kNatNetBones);
  HandPose untracked = Posed(1);
  for (HandRecord& r : untracked.bones) r.tracked = false;
  EXPECT_EQ(DropOf(Frame(5, {untracked})), DropReason::kNatNetUntracked);
  EXPECT_EQ(DropOf(Frame(5, {Posed(2)})), DropReason::kUnknownStream);  // no skeleton 2 described
  EXPECT_EQ(DropOf(Frame(5, {})), DropReason::kNatNetIgnored);         // markers only
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  std::vector<uint8_t> big = frame;
  Datagram d{big, kMotive, 1, true, 0};
  decoder.Decode(d, sink);
  EXPECT_EQ(sink.dropped(DropReason::kTooLarge), 1u);
}

TEST(NatNet, DefinitionsThatCannotBeASkeletonAreDroppedWithTheirReason) {
  const auto drop = [](std::vector<uint8_t> definitions) {
    natnet::Decoder decoder = PassiveV3();
    RecordingSink sink;
    Feed(decoder, sink, std::move(definitions));
    EXPECT_TRUE(sink.announcements.empty());
    return OnlyDrop(sink);
  };
  HandSkeleton two_roots = Builtin("Actor", 1);
  two_roots.bones[13].parent = 0;  // LThigh
  EXPECT_EQ(drop(Definitions({two_roots})), DropReason::kBadSkeleton);
  HandSkeleton cycle = Builtin("Actor", 1);
  cycle.bones[1].parent = 3;  // Ab under Chest, Chest under Ab
  EXPECT_EQ(drop(Definitions({cycle})), DropReason::kBadSkeleton);
  HandSkeleton repeated = Builtin("Actor", 1);
  repeated.bones[5].id = 2;
  EXPECT_EQ(drop(Definitions({repeated})), DropReason::kBadSkeleton);
  HandSkeleton same_name = Builtin("Actor", 1);
  same_name.bones[5].name = "Head";
  EXPECT_EQ(drop(Definitions({same_name})), DropReason::kBadSkeleton);
  HandSkeleton nan = Builtin("Actor", 1);
  nan.bones[3].offset.z = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(drop(Definitions({nan})), DropReason::kNonFinite);
  // 4.2: a rest rotation that is not one.
  natnet::DecoderOptions v42;
  v42.version = natnet::Version{4, 2};
  natnet::Decoder decoder(v42);
  RecordingSink sink;
  HandSkeleton stretched = Builtin("Actor", 1);
  stretched.bones[2].rest = Quat{0.0f, 0.0f, 0.0f, 1.5f};
  Feed(decoder, sink, Definitions({stretched}, true));
  EXPECT_EQ(OnlyDrop(sink), DropReason::kNotNormalized);
  // A skeleton whose stated size is nothing at all (the fuzzer's first find: a string read from no bytes).
  RecordingSink empty;
  Feed(decoder, empty, Message(5).Put<int32_t>(1).Put<int32_t>(2).Put<int32_t>(0).Done());
  EXPECT_EQ(OnlyDrop(empty), DropReason::kNatNetLayout);
  // A definition read with the wrong version's layout.
  EXPECT_EQ(drop(Definitions({Builtin("Actor", 1)}, true)), DropReason::kNatNetLayout);
  // One name for two skeletons: the first is the stream.
  natnet::Decoder twice = PassiveV3();
  RecordingSink both;
  Feed(twice, both, Definitions({Builtin("Actor", 1), Builtin("Actor", 2)}));
  EXPECT_EQ(OnlyDrop(both), DropReason::kBadSkeleton);
  ASSERT_EQ(both.announcements.size(), 1u);
  Feed(twice, both, Frame(1, {Posed(1)}));
  EXPECT_EQ(both.poses.size(), 1u);
}

TEST(NatNet, DatasetsAndSectionsWeDoNotUseAreSkipped) {
  // 3.0 definitions: a marker set, a force plate, a device and a camera before the skeleton.
  Message m(5);
  m.Put<int32_t>(5);
  m.Put<int32_t>(0).Text("Markers").Put<int32_t>(2).Text("a").Text("b");
  m.Put<int32_t>(3).Put<int32_t>(1).Text("FP-1");
  for (int i = 0; i < 2 + 3 + 144 + 12; ++i) m.Put(0.5f);
  m.Put<int32_t>(1).Put<int32_t>(0).Put<int32_t>(2).Text("Fx").Text("Fy");
  m.Put<int32_t>(4).Put<int32_t>(2).Text("EMG").Text("SN-2").Put<int32_t>(0).Put<int32_t>(0).Put<int32_t>(1).Text("ch");
  m.Put<int32_t>(5).Text("Camera 1").V3(Vec3(1.0f)).Q(kIdentityQuat);
  const std::vector<uint8_t> skeleton = Definitions({Builtin("Actor", 1)});
  m.Put<int32_t>(2);
  const std::vector<uint8_t> tail(skeleton.begin() + 12, skeleton.end());  // past the header, count and type
  for (uint8_t b : tail) m.Put(b);
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  Feed(decoder, sink, m.Done());
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.skeletons.size(), 1u);
  EXPECT_EQ(sink.skeletons[0], NatNetSkeleton());
  // A 3.0 frame with a marker set, legacy and labeled markers, a force plate and a device.
  Message f(7);
  f.Put<int32_t>(77);
  f.Put<int32_t>(1).Text("Markers").Put<int32_t>(2).V3(Vec3(1.0f)).V3(Vec3(2.0f));
  f.Put<int32_t>(1).V3(Vec3(3.0f));
  f.Put<int32_t>(0);  // rigid bodies
  const HandPose pose = Posed(1);
  f.Put<int32_t>(1).Put<int32_t>(1).Put(static_cast<int32_t>(pose.bones.size()));
  for (const HandRecord& r : pose.bones) f.Put(r.id).V3(r.position).Q(r.rotation).Put(0.0f).Put<int16_t>(1);
  f.Put<int32_t>(1).Put<int32_t>(5).V3(Vec3(4.0f)).Put(0.01f).Put<int16_t>(0).Put(0.0f);  // a labeled marker
  f.Put<int32_t>(1).Put<int32_t>(1).Put<int32_t>(2).Put<int32_t>(3).Put(1.0f).Put(2.0f).Put(3.0f).Put<int32_t>(1).Put(4.0f);
  f.Put<int32_t>(1).Put<int32_t>(2).Put<int32_t>(1).Put<int32_t>(2).Put(5.0f).Put(6.0f);
  f.Put<uint32_t>(0).Put<uint32_t>(0).Put(2.0).Put<uint64_t>(1).Put<uint64_t>(2).Put<uint64_t>(3).Put<int16_t>(0).Put<int32_t>(0);
  Feed(decoder, sink, f.Done());
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_EQ(sink.poses[0].sequence, 77u);
  EXPECT_EQ(sink.poses[0].rotations[3], pose.bones[3].rotation);
  // 4.2 definitions: an asset and a type this decoder never heard of, passed over by their sizes.
  natnet::DecoderOptions v42;
  v42.version = natnet::Version{4, 2};
  natnet::Decoder later(v42);
  const std::vector<uint8_t> sized = Definitions({Builtin("Actor", 1)}, true);
  Message g(5);
  g.Put<int32_t>(3);
  g.Put<int32_t>(6).Put<int32_t>(5).Put<uint8_t>(1).Put<uint32_t>(0xFFFFFFFF);
  g.Put<int32_t>(9).Put<int32_t>(0);
  for (auto it = sized.begin() + 8; it != sized.end(); ++it) g.Put(*it);  // the skeleton's type, size and description
  RecordingSink later_sink;
  Feed(later, later_sink, g.Done());
  EXPECT_EQ(later_sink.total_drops(), 0u);
  ASSERT_EQ(later_sink.skeletons.size(), 1u);
  EXPECT_EQ(later_sink.skeletons[0], NatNetSkeleton());
}

TEST(NatNet, RestRotationsOf42AreTheSkeletonsRests) {
  natnet::DecoderOptions v42;
  v42.version = natnet::Version{4, 2};
  natnet::Decoder decoder(v42);
  RecordingSink sink;
  HandSkeleton turned = Builtin("Actor", 1);
  const Quat quarter = Normalize(Quat{0.0f, 0.0f, 1.0f, 1.0f});  // 90 degrees about Z
  turned.bones[6].rest = quarter;  // LUArm
  Feed(decoder, sink, Definitions({turned}, true));
  ASSERT_EQ(sink.skeletons.size(), 1u);
  EXPECT_TRUE(test::RotationNear(sink.skeletons[0][6].rest_rotation, quarter, 1e-7));  // as the skeleton builder keeps it
  EXPECT_EQ(sink.skeletons[0][5].rest_rotation, kIdentityQuat);
}

TEST(NatNet, VersionsAfter42AreReadAs42) {
  Played motive;  // 4.2
  natnet::DecoderOptions options;
  options.version = natnet::ParseVersion("4.3");
  natnet::Decoder decoder(options);
  RecordingSink sink;
  Feed(decoder, sink, motive.Definitions());
  Feed(decoder, sink, motive.Frame(1, SomePose(0.0f), Vec3(0.0f)));
  EXPECT_EQ(sink.total_drops(), 0u);
  EXPECT_EQ(sink.poses.size(), 1u);
}

TEST(NatNet, HostsAndActorsAreBounded) {
  EXPECT_EQ(natnet::DecoderOptions{}.max_servers, 4u);
  EXPECT_EQ(natnet::DecoderOptions{}.max_actors, 64u);
  EXPECT_EQ(natnet::DecoderOptions{}.server_timeout_ns, 10'000'000'000u);
  natnet::DecoderOptions options;
  options.version = natnet::Version{3, 0};
  options.max_actors = 1;
  options.max_servers = 1;
  options.server_timeout_ns = 1'000'000'000;
  natnet::Decoder decoder(options);
  RecordingSink sink;
  Feed(decoder, sink, Definitions({Builtin("Alice", 1), Builtin("Bob", 2)}));
  EXPECT_EQ(sink.dropped(DropReason::kSourceSenders), 1u);
  ASSERT_EQ(sink.announcements.size(), 1u);
  EXPECT_EQ(sink.announcements[0].stream, "natnet:Alice");
  const net::Endpoint other = net::Endpoint::Parse("10.0.0.10:1511").value();
  Feed(decoder, sink, Definitions({Builtin("Carol", 3)}), 2'000'000, other);
  EXPECT_EQ(sink.dropped(DropReason::kSourceSenders), 2u);
  // The first host silent past the timeout: the second takes its place.
  Feed(decoder, sink, Definitions({Builtin("Carol", 3)}), 1'500'000'000, other);
  EXPECT_EQ(sink.announcements.back().stream, "natnet:Carol");
}

// --- Streams, sessions, restarts --------------------------------------------------------------------

TEST(NatNet, TwoSkeletonsAndARigidBodyAreThreeStreams) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  Feed(decoder, sink, Definitions({Builtin("Alice", 1), Builtin("Bob", 2)}, false, {{"Sword", 7, -1}}));
  ASSERT_EQ(sink.announcements.size(), 3u);
  EXPECT_EQ(sink.announcements[0].stream, "natnet:Sword");
  EXPECT_EQ(sink.announcements[1].stream, "natnet:Alice");
  EXPECT_EQ(sink.announcements[2].stream, "natnet:Bob");
  EXPECT_EQ(sink.skeletons[1], sink.skeletons[2]);
  EXPECT_EQ(sink.skeletons[1].size(), kNatNetBones);
  Feed(decoder, sink, Frame(10, {Posed(1, 0.1f), Posed(2, 0.2f)}, {{7, Vec3(1.0f, 2.0f, 3.0f), Quat{0.0f, 0.0f, 1.0f, 0.0f}}}));
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.poses.size(), 3u);
  EXPECT_EQ(sink.poses[0].stream, "natnet:Sword");
  EXPECT_EQ(sink.poses[0].root, Vec3(1.0f, 2.0f, 3.0f));
  EXPECT_EQ(sink.poses[1].stream, "natnet:Alice");
  EXPECT_EQ(sink.poses[2].stream, "natnet:Bob");
  // Local coordinates (positions equal the offsets): each rotation as sent, each actor its own.
  EXPECT_EQ(sink.poses[1].rotations[5], Posed(1, 0.1f).bones[5].rotation);
  EXPECT_EQ(sink.poses[2].rotations[5], Posed(2, 0.2f).bones[5].rotation);
  EXPECT_NE(sink.poses[1].session, sink.poses[2].session);
  // The sword out of the cameras' sight: its pose dropped, the skeletons' still there.
  Feed(decoder, sink, Frame(11, {Posed(1), Posed(2)}, {{7, Vec3(0.0f), kIdentityQuat, false}}));
  EXPECT_EQ(OnlyDrop(sink), DropReason::kNatNetUntracked);
  EXPECT_EQ(sink.poses.size(), 5u);
}

TEST(NatNet, AnActorThatLeavesAndComesBackGoesOnInItsSession) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  Feed(decoder, sink, Definitions({Builtin("Alice", 1), Builtin("Bob", 2)}));
  Feed(decoder, sink, Frame(10, {Posed(1), Posed(2)}));
  Feed(decoder, sink, Frame(11, {Posed(1)}));  // Bob walked out of the volume
  Feed(decoder, sink, Frame(12, {Posed(1)}));
  Feed(decoder, sink, Frame(13, {Posed(1), Posed(2)}));  // and back
  EXPECT_EQ(sink.total_drops(), 0u);
  std::vector<uint64_t> bob;
  uint64_t bob_session = 0;
  for (const auto& p : sink.poses) {
    if (p.stream != "natnet:Bob") continue;
    bob.push_back(p.sequence);
    if (bob_session == 0) bob_session = p.session;
    EXPECT_EQ(p.session, bob_session);
  }
  EXPECT_EQ(bob, (std::vector<uint64_t>{10, 13}));
}

TEST(NatNet, AMessageDroppedWholeChangesNothing) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  Feed(decoder, sink, Definitions({Builtin("Alice", 1)}));
  Feed(decoder, sink, Frame(10, {Posed(1)}));
  HandPose untracked = Posed(1);
  for (HandRecord& r : untracked.bones) r.tracked = false;
  Feed(decoder, sink, Frame(3, {untracked}));  // an earlier frame number, but no pose: no restart
  HandSkeleton two_roots = Builtin("Alice", 1);
  two_roots.bones[13].parent = 0;
  Feed(decoder, sink, Definitions({two_roots}));  // unusable: Alice stays as she was
  Feed(decoder, sink, Frame(11, {Posed(1)}));
  EXPECT_EQ(sink.dropped(DropReason::kNatNetUntracked), 1u);
  EXPECT_EQ(sink.dropped(DropReason::kBadSkeleton), 1u);
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_EQ(sink.poses[1].session, sink.poses[0].session);
  // A host that sends only what is dropped is not followed.
  Feed(decoder, sink, Frame(1, {Posed(1)}), 2'000'000, net::Endpoint::Parse("10.0.0.7:1511").value());
  EXPECT_EQ(sink.dropped(DropReason::kUnknownStream), 1u);
  EXPECT_EQ(decoder.Summary().find("natnet server 10.0.0.7"), std::string::npos) << decoder.Summary();
}

TEST(NatNet, DefinitionsOfNoSkeletonOrRigidBodyEndTheStreams) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  Feed(decoder, sink, Definitions({Builtin("Alice", 1)}));
  Feed(decoder, sink, Frame(1, {Posed(1)}));
  Feed(decoder, sink, Definitions({}));  // Motive's assets all removed
  EXPECT_EQ(sink.total_drops(), 0u);
  EXPECT_EQ(sink.announcements.size(), 1u);
  Feed(decoder, sink, Frame(2, {Posed(1)}));
  EXPECT_EQ(OnlyDrop(sink), DropReason::kUnknownStream);
  EXPECT_EQ(sink.poses.size(), 1u);
}

TEST(NatNet, UntrackedBonesKeepTheirLastTrackedValue) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  Feed(decoder, sink, Definitions({Builtin("Alice", 1)}));
  Feed(decoder, sink, Frame(1, {Posed(1, 0.1f)}));
  HandPose lost = Posed(1, 0.3f);
  lost.bones[8].tracked = false;  // LHand
  lost.bones[8].rotation = Quat{0.0f, 0.0f, 0.0f, 0.0f};  // what an untracked bone might carry
  Feed(decoder, sink, Frame(2, {lost}));
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_EQ(sink.poses[1].rotations[8], Posed(1, 0.1f).bones[8].rotation);
  EXPECT_EQ(sink.poses[1].rotations[7], Posed(1, 0.3f).bones[7].rotation);
}

TEST(NatNet, RestartsAreNewSessionsOfTheSameStreams) {
  Played motive;
  natnet::Decoder decoder;
  RecordingSink sink;
  const std::vector<Quat> pose = SomePose(0.0f);
  Feed(decoder, sink, motive.Definitions());
  Feed(decoder, sink, motive.Frame(9, pose, Vec3(0.0f)));
  Feed(decoder, sink, motive.Frame(10, pose, Vec3(0.0f)));
  Feed(decoder, sink, motive.Frame(0, pose, Vec3(0.0f)));  // the frame number goes back: Motive counts again
  // Definitions repeat: the same fingerprint and session, nothing to read again.
  Feed(decoder, sink, motive.Definitions());
  ASSERT_EQ(sink.announcements.size(), 2u);
  Feed(decoder, sink, motive.Frame(1, pose, Vec3(0.0f)));
  // A server info that differs from the last: Motive started again.
  Feed(decoder, sink, motive.Answer(std::vector<uint8_t>(natnet::ConnectRequest().begin(), natnet::ConnectRequest().end())));
  Feed(decoder, sink, motive.Frame(2, pose, Vec3(0.0f)));
  Played v41({4, 1});
  Feed(decoder, sink, v41.Answer(std::vector<uint8_t>(natnet::ConnectRequest().begin(), natnet::ConnectRequest().end())));
  Feed(decoder, sink, v41.Definitions());
  Feed(decoder, sink, v41.Frame(3, pose, Vec3(0.0f)));
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.poses.size(), 6u);
  EXPECT_EQ(sink.announcements[1].session, sink.poses[2].session);  // announced again in the new session
  EXPECT_EQ(sink.poses[0].session, sink.poses[1].session);
  EXPECT_NE(sink.poses[2].session, sink.poses[1].session);
  EXPECT_EQ(sink.poses[3].session, sink.poses[2].session);
  EXPECT_EQ(sink.poses[4].session, sink.poses[3].session);  // the first server info is no restart
  EXPECT_NE(sink.poses[5].session, sink.poses[4].session);  // another version is
  for (const auto& p : sink.poses) EXPECT_EQ(p.stream, "natnet:Performer");
  // A definition that differs (another performer's proportions): a new fingerprint and session.
  Skeleton taller = [] {
    SkeletonBuilder b("natnet");
    b.SetAxes(kNatNetAxes);
    for (const Joint& j : NatNetSkeleton().joints()) b.Add(j.name, j.parent < 0 ? "" : NatNetSkeleton()[j.parent].name, j.offset * 1.1f);
    return b.Build().value();
  }();
  emulators::Datagrams out;
  emulators::MakeNatNet(taller, {"Performer", 3}, {4, 1}).value()->Describe(out);
  Feed(decoder, sink, std::vector<uint8_t>(out[0].begin(), out[0].end()));
  const auto& last = sink.announcements.back();
  EXPECT_NE(last.session, sink.poses[5].session);
  EXPECT_NEAR(sink.skeletons.back()[0].offset.y, 0.95f * 1.1f, 1e-6);
}

TEST(NatNet, BonesNamedAfterTheirSkeletonLoseThePrefix) {
  natnet::Decoder decoder = PassiveV3();
  RecordingSink sink;
  HandSkeleton prefixed = Builtin("Performer", 1);
  for (HandBone& b : prefixed.bones) b.name = "Performer_" + b.name;
  Feed(decoder, sink, Definitions({prefixed}));
  ASSERT_EQ(sink.skeletons.size(), 1u);
  EXPECT_EQ(sink.skeletons[0], NatNetSkeleton());
}

TEST(NatNet, TheCoordinatesSettingWinsOverThePositions) {
  // Global bones read as local give other rotations; the setting wins over what the positions suggest.
  Played motive;
  natnet::DecoderOptions options;
  options.coordinates = natnet::Coordinates::kLocal;
  natnet::Decoder decoder(options);
  RecordingSink sink;
  Feed(decoder, sink, motive.Definitions());
  const std::vector<Quat> pose = SomePose(1.0f);
  Feed(decoder, sink, motive.Frame(1, pose, Vec3(0.0f)));
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_FALSE(test::RotationNear(sink.poses[0].rotations[3], pose[3], 1e-3));
  EXPECT_NE(decoder.Summary().find("local coordinates"), std::string::npos);
}

// --- The client's conversation ------------------------------------------------------------------------

std::vector<uint16_t> Sent(natnet::Decoder& decoder, uint64_t now_ns) {
  std::array<OutgoingDatagram, kMaxOutgoing> out;
  std::vector<uint16_t> ids;
  const size_t n = decoder.Outgoing(now_ns, out);
  for (size_t i = 0; i < n; ++i) {
    EXPECT_EQ(out[i].to, net::Endpoint::Parse("10.0.0.9:1510").value());
    ids.push_back(static_cast<uint16_t>(out[i].bytes[0] | out[i].bytes[1] << 8));
  }
  return ids;
}

TEST(NatNet, AClientConnectsAsksForDefinitionsAndKeepsAlive) {
  const uint64_t s = 1'000'000'000;
  using Ids = std::vector<uint16_t>;
  {
    natnet::Decoder passive;
    EXPECT_EQ(Sent(passive, s), Ids{});
    EXPECT_EQ(Sent(passive, 10 * s), Ids{});
  }
  natnet::DecoderOptions options = natnet::ParseDecoderOptions(Settings{{"server", "10.0.0.9"}}).value();
  natnet::Decoder decoder(options);
  RecordingSink sink;
  Played motive;
  const std::vector<uint8_t> connect(natnet::ConnectRequest().begin(), natnet::ConnectRequest().end());
  EXPECT_EQ(Sent(decoder, s), Ids{0});        // NAT_CONNECT
  EXPECT_EQ(Sent(decoder, s + s / 2), Ids{});  // not again before a second has passed
  EXPECT_EQ(Sent(decoder, 2 * s), Ids{0});
  Feed(decoder, sink, motive.Answer(connect), 2 * s + 1);  // NAT_SERVERINFO (unicast)
  EXPECT_EQ(Sent(decoder, 2 * s + 2), Ids{4});  // NAT_REQUEST_MODELDEF
  EXPECT_EQ(Sent(decoder, 3 * s + 2), Ids{4});  // unanswered: again
  Feed(decoder, sink, motive.Answer({4, 0, 0, 0}), 3 * s + 3);
  EXPECT_EQ(Sent(decoder, 3 * s + 4), Ids{10});  // NAT_KEEPALIVE, every second
  EXPECT_EQ(Sent(decoder, 3 * s + 5), Ids{});
  Feed(decoder, sink, motive.Frame(1, SomePose(0.0f), Vec3(0.0f)), 4 * s);
  EXPECT_EQ(Sent(decoder, 4 * s + 4), Ids{10});
  // A frame saying the tracked models changed: the definitions once more, at most every 250 ms.
  std::vector<uint8_t> changed = motive.Frame(2, SomePose(0.0f), Vec3(0.0f));
  changed[changed.size() - 6] = natnet::kFrameModelsChanged;
  Feed(decoder, sink, changed, 4 * s + 5);
  EXPECT_EQ(Sent(decoder, 4 * s + 6), Ids{4});
  Feed(decoder, sink, changed, 4 * s + 7);
  EXPECT_EQ(Sent(decoder, 4 * s + 8), Ids{});
  EXPECT_EQ(Sent(decoder, 4 * s + s / 4 + 8), Ids{4});
  // Frames from another host say nothing of Motive's: three seconds without it, and it connects again.
  Feed(decoder, sink, motive.Frame(3, SomePose(0.0f), Vec3(0.0f)), 6 * s, net::Endpoint::Parse("10.0.0.77:1511").value());
  EXPECT_EQ(Sent(decoder, 7 * s + s / 2), Ids{0});
  EXPECT_EQ(sink.poses.size(), 3u);
  EXPECT_NE(decoder.Summary().find("natnet client of 10.0.0.9:1510:"), std::string::npos) << decoder.Summary();
  // Multicast: no keep-alives.
  natnet::Decoder multicast(options);
  Message info(1);
  for (int i = 0; i < 256; ++i) info.Put<uint8_t>(0);
  info.Put<uint32_t>(0).Put<uint8_t>(3).Put<uint8_t>(0).Put<uint16_t>(0).Put<uint64_t>(1000).Put<uint16_t>(1511).Put<uint8_t>(1).Put<uint32_t>(0);
  EXPECT_EQ(Sent(multicast, s), Ids{0});
  Feed(multicast, sink, info.Done(), s + 1);
  EXPECT_EQ(Sent(multicast, s + 2), Ids{4});
  Feed(multicast, sink, Definitions({Builtin("Actor", 1)}), s + 3);
  EXPECT_EQ(Sent(multicast, s + 4), Ids{});
  EXPECT_EQ(Sent(multicast, 2 * s + 4), Ids{});
}

TEST(NatNet, ListenerSettingsAreCheckedWhereTheyAreGiven) {
  Result<natnet::DecoderOptions> ok =
      natnet::ParseDecoderOptions(Settings{{"server", "10.1.2.3"}, {"version", "4.1"}, {"coordinates", "global"}});
  ASSERT_TRUE(ok.ok()) << ok.message();
  EXPECT_EQ(*ok->server, net::Endpoint::Parse("10.1.2.3:1510").value());
  EXPECT_EQ(*ok->version, (natnet::Version{4, 1}));
  EXPECT_EQ(ok->coordinates, natnet::Coordinates::kGlobal);
  EXPECT_EQ(natnet::ParseDecoderOptions(Settings{{"server", "10.1.2.3:1600"}})->server->port(), 1600);
  for (const auto& [key, value, says] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"server", "[nope", "server:"}, {"version", "5.0", "version:"}, {"version", "4", "version:"},
           {"version", "1.9", "version:"}, {"coordinates", "sideways", "coordinates:"}, {"interface", "x", "unknown setting"}}) {
    const Result<natnet::DecoderOptions> bad = natnet::ParseDecoderOptions(Settings{{key, value}});
    ASSERT_FALSE(bad.ok()) << key << " " << value;
    EXPECT_NE(bad.message().find(says), std::string::npos) << bad.message();
  }
  // Through the configuration file: the listener row takes these settings, and the line is named.
  Result<server::ServerConfig> config =
      server::ParseServerConfig("listen natnet 239.255.42.99:1511 server 10.0.0.5 version 4.1 coordinates local\n", "test.conf");
  ASSERT_TRUE(config.ok()) << config.message();
  const Result<server::ServerConfig> wrong = server::ParseServerConfig("listen natnet 0.0.0.0 coordinates sideways\n", "test.conf");
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.message().find("test.conf:1"), std::string::npos) << wrong.message();
  EXPECT_NE(wrong.message().find("coordinates"), std::string::npos) << wrong.message();
  const ListenerKind& kind = *FindListenerKind("natnet").value();
  EXPECT_EQ(kind.default_port, natnet::kDataPort);
  EXPECT_EQ(ParseListenAddress(kind, "0.0.0.0")->port(), 1511);
}

}  // namespace
}  // namespace animera
