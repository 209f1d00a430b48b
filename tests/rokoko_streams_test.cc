// SPDX-License-Identifier: MIT
//
// The Rokoko Studio decoder's streams (rokoko_harness.h): duplicates and restarts by timestamp, two actors at
// once and one that goes and comes back, actors named twice, the bound on actors, an actor's dimensions, and
// the announcement's repeats.
#include <string>
#include <vector>

#include "rokoko_harness.h"

namespace animera {
namespace {

using namespace rokoko_harness;

TEST(Rokoko, ARepeatedTimestampIsADuplicateAndATimestampBackIsARestart) {
  Studio studio;
  rokoko::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, studio.Frame(10, Rest()), 1'000'000);
  Feed(decoder, sink, studio.Frame(10, Rest()), 2'000'000);
  EXPECT_EQ(sink.dropped(DropReason::kDuplicate), 1u);
  // A frame lost on the way: Studio numbers no frames, so the next one is counted as the next.
  Feed(decoder, sink, studio.Frame(12, Rest()), 3'000'000);
  // Studio's clock starts again.
  Feed(decoder, sink, studio.Frame(0, Rest()), 4'000'000);
  Feed(decoder, sink, studio.Frame(1, Rest()), 5'000'000);
  ASSERT_EQ(sink.poses.size(), 4u);
  EXPECT_EQ(sink.poses[1].sequence, sink.poses[0].sequence + 1);
  EXPECT_EQ(sink.poses[1].session, sink.poses[0].session);
  EXPECT_NE(sink.poses[2].session, sink.poses[1].session);
  EXPECT_EQ(sink.poses[2].sequence, 0u);
  EXPECT_EQ(sink.poses[3].sequence, 1u);
  EXPECT_EQ(sink.poses[3].session, sink.poses[2].session);
  // The restart is announced with its session, the skeleton the same.
  ASSERT_EQ(sink.announcements.size(), 2u);
  EXPECT_EQ(sink.announcements[1].session, sink.poses[2].session);
  EXPECT_EQ(sink.announcements[1].skeleton, sink.announcements[0].skeleton);
  // Studio on another socket: a new session too.
  Feed(decoder, sink, studio.Frame(2, Rest()), 6'000'000, 50001);
  ASSERT_EQ(sink.poses.size(), 5u);
  EXPECT_NE(sink.poses[4].session, sink.poses[3].session);
  EXPECT_NE(decoder.Summary().find("rokoko actor Performer: stream rokoko:Performer from 127.0.0.1:50001, 5 frames, 2 restarts"),
            std::string::npos)
      << decoder.Summary();
}

TEST(Rokoko, TwoActorsAtOnceAndOneThatGoesAndComesBack) {
  emulators::RokokoScene both;
  both.more_actors = {"Second"};
  Studio two(both, "First"), one({}, "First");
  rokoko::Decoder decoder;  // an actor may be missing for 1 s
  RecordingSink sink;
  const std::vector<Quat> pose = Bent();
  Feed(decoder, sink, two.Frame(0, pose, Vec3(0.0f, 0.95f, 0.0f)), 1'000'000);
  ASSERT_EQ(sink.poses.size(), 2u);
  ASSERT_EQ(sink.announcements.size(), 2u);
  EXPECT_EQ(sink.poses[0].stream, "rokoko:First");
  EXPECT_EQ(sink.poses[1].stream, "rokoko:Second");
  EXPECT_NE(sink.poses[0].session, sink.poses[1].session);
  EXPECT_EQ(sink.poses[1].root, Vec3(1.0f, 0.95f, 0.0f));
  for (size_t j = 0; j < kRokokoJoints; ++j) EXPECT_TRUE(test::RotationNear(sink.poses[1].rotations[j], pose[j], 1e-6));
  // The second actor leaves for half a second and comes back: the same run, its next frame.
  for (uint64_t k = 1; k <= 30; ++k) Feed(decoder, sink, one.Frame(k, pose), 1'000'000 + k * 16'666'667);
  Feed(decoder, sink, two.Frame(31, pose), 1'000'000 + 31 * 16'666'667);
  ASSERT_EQ(sink.poses.size(), 2u + 30u + 2u);
  const RecordingSink::Pose& back = sink.poses.back();
  EXPECT_EQ(back.stream, "rokoko:Second");
  EXPECT_EQ(back.session, sink.poses[1].session);
  EXPECT_EQ(back.sequence, 1u);
  // Gone for longer than the timeout: a new run when it comes back.
  for (uint64_t k = 32; k <= 120; ++k) Feed(decoder, sink, one.Frame(k, pose), 1'000'000 + k * 16'666'667);
  Feed(decoder, sink, two.Frame(121, pose), 1'000'000 + 121 * 16'666'667);
  const RecordingSink::Pose& again = sink.poses.back();
  EXPECT_EQ(again.stream, "rokoko:Second");
  EXPECT_NE(again.session, back.session);
  EXPECT_EQ(again.sequence, 0u);
  EXPECT_EQ(sink.total_drops(), 0u);
  // The first actor never left: one session, a frame each 1/60 s.
  uint64_t first_frames = 0;
  for (const auto& p : sink.poses) {
    if (p.stream != "rokoko:First") continue;
    EXPECT_EQ(p.session, sink.poses[0].session);
    EXPECT_EQ(p.sequence, first_frames++);
  }
  EXPECT_EQ(first_frames, 122u);
}

TEST(Rokoko, AnActorNamedTwiceInOneFrameIsUsedOnce) {
  emulators::RokokoScene twice;
  twice.more_actors = {"Performer"};
  Studio studio(twice);
  rokoko::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, studio.Frame(0, Rest()));
  EXPECT_EQ(OnlyDrop(sink), DropReason::kDuplicate);
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_EQ(sink.poses[0].root, Vec3(0.0f, 0.95f, 0.0f));  // the first entry's, not the second's (1 m along +X)
}

TEST(Rokoko, SixteenActorsAreFollowedByDefault) {
  emulators::RokokoScene crowd;
  for (int k = 2; k <= 17; ++k) crowd.more_actors.push_back("Actor " + std::to_string(k));
  Studio studio(crowd, "Actor 1");
  rokoko::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, studio.Frame(0, Rest()));
  EXPECT_EQ(OnlyDrop(sink), DropReason::kSourceSenders);
  EXPECT_EQ(sink.poses.size(), 16u);
  EXPECT_EQ(sink.poses.back().stream, "rokoko:Actor 16");
}

TEST(Rokoko, ActorsAreBoundedAndASilentOneMakesRoom) {
  emulators::RokokoScene three;
  three.more_actors = {"B", "C"};
  Studio studio(three, "A"), later({}, "D");
  rokoko::DecoderOptions options;
  options.max_actors = 2;
  rokoko::Decoder decoder(options);
  RecordingSink sink;
  Feed(decoder, sink, studio.Frame(0, Rest()), 1'000'000);
  EXPECT_EQ(sink.dropped(DropReason::kSourceSenders), 1u);  // C: a third actor in one frame
  ASSERT_EQ(sink.poses.size(), 2u);
  // D comes while A and B are followed and not yet silent long enough...
  Feed(decoder, sink, later.Frame(1, Rest()), 500'000'000);
  EXPECT_EQ(sink.dropped(DropReason::kSourceSenders), 2u);
  // ... and once they have been.
  Feed(decoder, sink, later.Frame(2, Rest()), 1'500'000'000);
  ASSERT_EQ(sink.poses.size(), 3u);
  EXPECT_EQ(sink.poses[2].stream, "rokoko:D");
}

TEST(Rokoko, AnActorsDimensionsScaleItsSkeleton) {
  Studio studio(Plain());
  const std::string frame = studio.Json(1, Rest());
  ASSERT_NE(frame.find("\"totalHeight\":1.75,\"hipHeight\":0.95"), std::string::npos) << frame.substr(0, 600);
  rokoko::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, frame, 1'000'000);
  // Legs 10 % longer, the body above the hip 20 % shorter: 1.045 + 0.64 = 1.685 m.
  Feed(decoder, sink, Replace(Replace(studio.Json(2, Rest()), "\"totalHeight\":1.75", "\"totalHeight\":1.685"), "\"hipHeight\":0.95",
                              "\"hipHeight\":1.045"),
       2'000'000);
  ASSERT_EQ(sink.announcements.size(), 2u);
  EXPECT_EQ(sink.skeletons[0], RokokoSkeleton());
  EXPECT_NE(sink.announcements[1].fingerprint, sink.announcements[0].fingerprint);
  ASSERT_EQ(sink.poses.size(), 2u);
  EXPECT_NE(sink.poses[1].session, sink.poses[0].session);
  const Skeleton& scaled = sink.skeletons[1];
  const Skeleton& built_in = RokokoSkeleton();
  for (const char* leg : {"leftUpLeg", "leftLeg", "rightFoot", "rightToe"}) {
    const int j = built_in.Find(leg);
    EXPECT_NEAR(glm::length(scaled[j].offset), 1.1 * glm::length(built_in[j].offset), 1e-6) << leg;
  }
  for (const char* upper : {"spine", "neck", "leftLowerArm", "rightIndexMedial"}) {
    const int j = built_in.Find(upper);
    EXPECT_NEAR(glm::length(scaled[j].offset), 0.8 * glm::length(built_in[j].offset), 1e-6) << upper;
  }
  EXPECT_NEAR(scaled[0].offset.y, 1.045, 1e-6);
  const RestPose rest = ComputeRestPose(scaled);
  const int head = scaled.Find("head");
  EXPECT_NEAR((rest.world_position[head] + rest.world_rotation[head] * glm::dvec3(*scaled[head].end_site)).y, 1.685, 1e-5);
  for (size_t j = 0; j < scaled.size(); ++j) EXPECT_EQ(scaled[j].rest_rotation, built_in[j].rest_rotation);
}

TEST(Rokoko, TheAnnouncementRepeatsOnceASecond) {
  Studio studio;
  rokoko::Decoder decoder;
  RecordingSink sink;
  for (uint64_t k = 0; k < 150; ++k) Feed(decoder, sink, studio.Frame(k, Rest()), 1'000'000 + k * 16'666'667);
  ASSERT_EQ(sink.poses.size(), 150u);
  ASSERT_EQ(sink.announcements.size(), 3u);  // at 0, 1 and 2 s
  EXPECT_EQ(sink.announcements[2].fingerprint, sink.announcements[0].fingerprint);
}

}  // namespace
}  // namespace animera
