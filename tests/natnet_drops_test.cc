// SPDX-License-Identifier: MIT
//
// The NatNet decoder's drops (natnet_harness.h): each kind of bad message and each definition that cannot
// be a skeleton dropped with its reason, what it skips, rest rotations of 4.2, later versions, and bounds.
#include <cstring>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "natnet_harness.h"

namespace animera {
namespace {

using namespace natnet_harness;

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

}  // namespace
}  // namespace animera
