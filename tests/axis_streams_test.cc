// SPDX-License-Identifier: MIT
//
// The Axis Neuron decoder's streams (axis_harness.h): restarts as new sessions, several avatars, one
// leaving and coming back, their names, bounded sockets, and the listener's settings.
#include <optional>

#include "io/formats.h"
#include "protocols/registry/listeners.h"
#include "server/config.h"
#include "axis_harness.h"

namespace animera {
namespace {

using namespace axis_harness;

TEST(Axis, RestartsAreNewSessionsOfTheSameStream) {
  Emulated neuron;
  axis::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, neuron.One(9));
  Feed(decoder, sink, neuron.One(10));
  Feed(decoder, sink, neuron.One(0));                       // the frame number goes back: a new run
  Feed(decoder, sink, neuron.One(1), 50001);                // another source port: Axis Neuron started again
  Feed(decoder, sink, neuron.One(0xFFFFFFFFu), 50001);      // forward...
  Feed(decoder, sink, neuron.One(0x100000000ull), 50001);   // ... and around: the same run
  ASSERT_EQ(sink.poses.size(), 6u);
  EXPECT_EQ(sink.poses[1].session, sink.poses[0].session);
  EXPECT_EQ(sink.poses[1].sequence, 10u);
  EXPECT_NE(sink.poses[2].session, sink.poses[1].session);
  EXPECT_NE(sink.poses[3].session, sink.poses[2].session);
  EXPECT_EQ(sink.poses[4].session, sink.poses[3].session);
  EXPECT_EQ(sink.poses[5].session, sink.poses[4].session);
  EXPECT_EQ(sink.poses[5].sequence, 0x100000000ull);
  for (const auto& p : sink.poses) EXPECT_EQ(p.stream, "axis:Performer");
  // Each new session is announced before its first frame.
  ASSERT_EQ(sink.announcements.size(), 3u);
  EXPECT_EQ(sink.announcements[1].session, sink.poses[2].session);
  EXPECT_EQ(sink.announcements[2].session, sink.poses[3].session);
  EXPECT_NE(sink.announcements[1].fingerprint, sink.announcements[0].fingerprint);

  // Forms without frame numbers: a second of silence is a new run; frames are counted from 1.
  emulators::AxisOptions sdk;
  sdk.header = emulators::AxisOptions::Header::kSdk;
  Emulated old(sdk);
  axis::Decoder counting;
  RecordingSink counted;
  Feed(counting, counted, old.One(100), 50000, kSecond);
  Feed(counting, counted, old.One(101), 50000, kSecond + kSecond / 2);
  Feed(counting, counted, old.One(102), 50000, 3 * kSecond);
  ASSERT_EQ(counted.poses.size(), 3u);
  EXPECT_EQ(counted.poses[0].sequence, 1u);
  EXPECT_EQ(counted.poses[1].sequence, 2u);
  EXPECT_EQ(counted.poses[1].session, counted.poses[0].session);
  EXPECT_NE(counted.poses[2].session, counted.poses[1].session);
  EXPECT_EQ(counted.poses[2].sequence, 1u);
}

TEST(Axis, SeveralAvatarsAreStreamsOfTheirOwnAndOneMayLeaveAndComeBack) {
  Emulated alice({}, "Alice", 0), bob({}, "Bob", 1), carol({}, "Carol", 2);
  axis::DecoderOptions options;
  options.max_avatars = 2;
  options.sender_timeout_ns = 2 * kSecond;
  axis::Decoder decoder(options);
  RecordingSink sink;
  for (uint64_t f = 1; f <= 3; ++f) {
    Feed(decoder, sink, alice.One(f), 50000, f * kSecond / 10);
    Feed(decoder, sink, bob.One(100 + f), 50000, f * kSecond / 10);
  }
  ASSERT_EQ(sink.poses.size(), 6u);
  EXPECT_EQ(sink.poses[0].stream, "axis:Alice");
  EXPECT_EQ(sink.poses[1].stream, "axis:Bob");
  EXPECT_NE(sink.poses[0].session, sink.poses[1].session);
  EXPECT_EQ(sink.poses[5].sequence, 103u);
  EXPECT_EQ(sink.announcements.size(), 2u);
  // A third avatar while both are live is over the bound.
  Feed(decoder, sink, carol.One(1), 50000, kSecond);
  EXPECT_EQ(sink.dropped(DropReason::kSourceSenders), 1u);
  // Bob drops out for a while and comes back where he was: the same stream and run.
  for (uint64_t f = 4; f <= 10; ++f) Feed(decoder, sink, alice.One(f), 50000, f * kSecond / 10 + kSecond / 2);
  Feed(decoder, sink, bob.One(150), 50000, kSecond + kSecond / 2);
  ASSERT_EQ(sink.poses.back().stream, "axis:Bob");
  EXPECT_EQ(sink.poses.back().session, sink.poses[1].session);
  EXPECT_EQ(sink.poses.back().sequence, 150u);
  // Bob leaves past the timeout: Carol takes his room, and Bob coming back later is a new session.
  Feed(decoder, sink, alice.One(11), 50000, 4 * kSecond);
  Feed(decoder, sink, carol.One(1), 50000, 4 * kSecond);
  EXPECT_EQ(sink.poses.back().stream, "axis:Carol");
  Feed(decoder, sink, alice.One(12), 50000, 7 * kSecond);
  Feed(decoder, sink, bob.One(151), 50000, 7 * kSecond);
  ASSERT_EQ(sink.poses.back().stream, "axis:Bob");
  EXPECT_NE(sink.poses.back().session, sink.poses[1].session);
  EXPECT_EQ(sink.dropped(DropReason::kSourceSenders), 1u);
  const std::string summary = decoder.Summary();
  EXPECT_NE(summary.find("stream axis:Alice"), std::string::npos) << summary;
  EXPECT_NE(summary.find("stream axis:Bob"), std::string::npos) << summary;

  // The string form may carry several avatars' frames in one datagram.
  axis::Decoder text;
  RecordingSink both;
  Feed(text, both, Text(0, "Alice", Rotations(Vec3(0, 90, 0))) + Text(1, "Bob", Rotations(Vec3(50, 90, 0))));
  ASSERT_EQ(both.poses.size(), 2u);
  EXPECT_EQ(both.poses[0].stream, "axis:Alice");
  EXPECT_EQ(both.poses[1].stream, "axis:Bob");
  EXPECT_EQ(both.poses[1].root, Vec3(50, 90, 0));
}

TEST(Axis, StreamsAreNamedByTheAvatarOrItsIndex) {
  axis::Decoder decoder;
  RecordingSink sink;
  Header unnamed;
  unnamed.index = 5;
  unnamed.name = "";
  Feed(decoder, sink, Binary(unnamed, Rotations(Vec3(0, 90, 0))));
  Header control = unnamed;
  control.index = 6;
  control.name = "A\x01";
  Feed(decoder, sink, Binary(control, Rotations(Vec3(0, 90, 0))));
  Header sdk;
  sdk.v11 = false;
  sdk.index = 7;
  sdk.name = "Studio Avatar";
  Feed(decoder, sink, Binary(sdk, Rotations(Vec3(0, 90, 0))));
  Feed(decoder, sink, Text(8, "\xe6\xbc\x94\xe5\x91\x98", Rotations(Vec3(0, 90, 0))));  // UTF-8 in the string form
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.poses.size(), 4u);
  EXPECT_EQ(sink.poses[0].stream, "axis:5");
  EXPECT_EQ(sink.poses[1].stream, "axis:6");
  EXPECT_EQ(sink.poses[2].stream, "axis:Studio Avatar");
  EXPECT_EQ(sink.poses[3].stream, "axis:8");
  EXPECT_NE(decoder.Summary().find("axis avatar 7 from 127.0.0.1: stream axis:Studio Avatar, 1 frames, binary (sdk header)"),
            std::string::npos)
      << decoder.Summary();
}

TEST(Axis, SocketsAreBounded) {
  // As the listener makes it: 16 sockets and 32 avatars, 10 s of silence to make room.
  EXPECT_EQ(axis::DecoderOptions{}.max_senders, 16u);
  EXPECT_EQ(axis::DecoderOptions{}.max_avatars, 32u);
  EXPECT_EQ(axis::DecoderOptions{}.sender_timeout_ns, 10 * kSecond);
  EXPECT_EQ(axis::kMaxPendingBytes, 16384u);
  Emulated neuron;
  axis::DecoderOptions options;
  options.max_senders = 1;
  options.sender_timeout_ns = kSecond;
  axis::Decoder decoder(options);
  RecordingSink sink;
  Feed(decoder, sink, neuron.One(1), 50000, kSecond);
  Feed(decoder, sink, neuron.One(2), 50001, kSecond);
  EXPECT_EQ(OnlyDrop(sink), DropReason::kSourceSenders);
  Feed(decoder, sink, neuron.One(3), 50001, 3 * kSecond);  // the first socket silent past the timeout
  EXPECT_EQ(sink.poses.size(), 2u);
}

// The listener row: `skeleton FILE` takes the performer's export and refuses another skeleton, naming
// the file; `rotation ORDER` is Axis Neuron's rotation order.
TEST(Axis, TheListenerTakesTheExportAndTheRotationOrder) {
  const ListenerKind& kind = *FindListenerKind("axis").value();
  EXPECT_EQ(kind.default_port, 7002);
  EXPECT_EQ(kind.flag, "axis-in");
  EXPECT_EQ(ParseListenAddress(kind, "0.0.0.0").value().port(), 7002);

  const std::string path = test::TestData("axis/test.bvh");
  ListenerSettings settings;
  Skeleton performer = LoadCharacter(path, SkeletonOnly()).value().skeleton;
  settings.skeleton = std::make_shared<const Skeleton>(performer);
  settings.skeleton_file = path;
  settings.options = {{"rotation", "zxy"}};
  std::unique_ptr<IngressDecoder> decoder = kind.make(settings).value();
  RecordingSink sink;
  Feed(*decoder, sink, Binary(Header{}, Rotations(Vec3(0, 90, 0), 14, {90, 0, 0})));
  ASSERT_EQ(sink.skeletons.size(), 1u);
  EXPECT_EQ(sink.skeletons[0], performer);
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[14], FromGlm(glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 0, 1))), 1e-6));

  // A taller performer's export: its offsets and end sites are the stream's.
  SkeletonBuilder taller("taller");
  for (const Joint& j : performer.joints()) {
    taller.Add(j.name, j.parent < 0 ? "" : performer[static_cast<size_t>(j.parent)].name, j.offset * 1.1f, kIdentityQuat,
               j.end_site ? std::optional<Vec3>(*j.end_site * 1.1f) : std::nullopt);
  }
  settings.skeleton = std::make_shared<const Skeleton>(taller.Build().value());
  settings.options.clear();
  decoder = kind.make(settings).value();
  Feed(*decoder, sink, Binary(Header{}, Rotations(Vec3(0, 90, 0))));
  ASSERT_EQ(sink.skeletons.size(), 2u);
  EXPECT_EQ(sink.skeletons[1], *settings.skeleton);
  EXPECT_NEAR(sink.skeletons[1][0].offset.y, 106.864f * 1.1f, 1e-3);
  EXPECT_NEAR(sink.skeletons[1][12].end_site->y, 18.4f * 1.1f, 1e-4);

  ListenerSettings other;
  other.skeleton = std::make_shared<const Skeleton>(LoadCharacter("humanik", SkeletonOnly()).value().skeleton);
  other.skeleton_file = "humanik.bvh";
  Result<std::unique_ptr<IngressDecoder>> refused = kind.make(other);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("humanik.bvh"), std::string::npos) << refused.message();
  EXPECT_NE(refused.message().find("59"), std::string::npos) << refused.message();
  // An Axis Studio skeleton (Neck1 for Spine3): the same count, other bones.
  SkeletonBuilder studio("studio");
  for (const Joint& j : AxisSkeleton().joints()) {
    studio.Add(j.name == "Spine3" ? "Neck1" : j.name, j.parent < 0 ? "" : (AxisSkeleton()[j.parent].name == "Spine3" ? "Neck1" : AxisSkeleton()[j.parent].name),
               j.offset);
  }
  other.skeleton = std::make_shared<const Skeleton>(studio.Build().value());
  other.skeleton_file = "studio.bvh";
  refused = kind.make(other);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("studio.bvh: joint 10"), std::string::npos) << refused.message();
  EXPECT_NE(refused.message().find("Neck1"), std::string::npos) << refused.message();

  // Rest rotations or other axes would change what the floats mean.
  SkeletonBuilder turned("turned");
  for (const Joint& j : AxisSkeleton().joints()) {
    turned.Add(j.name, j.parent < 0 ? "" : AxisSkeleton()[static_cast<size_t>(j.parent)].name, j.offset,
               j.name == "LeftArm" ? FromGlm(glm::angleAxis(0.5f, glm::vec3(0, 0, 1))) : kIdentityQuat);
  }
  other.skeleton = std::make_shared<const Skeleton>(turned.Build().value());
  other.skeleton_file = "turned.skel";
  refused = kind.make(other);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("turned.skel: joint 'LeftArm' has a rest rotation"), std::string::npos) << refused.message();
  SkeletonBuilder metres("metres");
  metres.SetAxes(AxisConvention{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 1.0});
  for (const Joint& j : AxisSkeleton().joints()) {
    metres.Add(j.name, j.parent < 0 ? "" : AxisSkeleton()[static_cast<size_t>(j.parent)].name, j.offset * 0.01f);
  }
  other.skeleton = std::make_shared<const Skeleton>(metres.Build().value());
  other.skeleton_file = "metres.skel";
  refused = kind.make(other);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("metres.skel: axes"), std::string::npos) << refused.message();

  ListenerSettings order;
  order.options = {{"rotation", "YXY"}};
  refused = kind.make(order);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("rotation"), std::string::npos) << refused.message();

  // In a configuration file, the error names the line and the file.
  Result<server::ServerConfig> config = server::ParseServerConfig(
      "listen axis 127.0.0.1 skeleton " + test::BuiltinCharacter("humanik.skel") + "\n", "studio.conf");
  ASSERT_FALSE(config.ok());
  EXPECT_NE(config.message().find("studio.conf:1"), std::string::npos) << config.message();
  EXPECT_NE(config.message().find(test::BuiltinCharacter("humanik.skel")), std::string::npos) << config.message();
  config = server::ParseServerConfig("listen axis 0.0.0.0 skeleton " + path + " rotation YXZ\n", "studio.conf");
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->AddressesOf("axis"), std::vector<std::string>{"0.0.0.0"});
}

}  // namespace
}  // namespace animera
