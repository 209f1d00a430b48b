// SPDX-License-Identifier: MIT
//
// The Xsens MVN decoder's streams (xsens_harness.h): restarts as new sessions, a new T-pose as a new
// skeleton, characters as streams of their own, names once per host, time codes, and the bound on characters.
#include <string>
#include <vector>

#include "xsens_harness.h"

namespace animera {
namespace {

using namespace xsens_harness;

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

}  // namespace
}  // namespace animera
