// SPDX-License-Identifier: MIT
//
// The NatNet decoder (natnet_harness.h): the public NatNet 3.0 samples (python_natnet's), our emulator's
// messages in every version it streams, a frame decoded without allocating, and the client's conversation
// with invented times. Drops: natnet_drops_test.cc; streams and restarts: natnet_streams_test.cc.
#include <array>
#include <cmath>
#include <fstream>
#include <iterator>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "allocation_counter.h"
#include "protocols/registry/listeners.h"
#include "server/config.h"
#include "natnet_harness.h"

namespace animera {
namespace {

using namespace natnet_harness;
using Settings = std::vector<std::pair<std::string, std::string>>;

std::vector<uint8_t> Sample(const std::string& name) {
  std::ifstream in(test::TestData("natnet/" + name), std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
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
