// SPDX-License-Identifier: MIT
//
// The Rokoko Studio decoder (rokoko_harness.h): a hand-built T-pose and a bent elbow, the built-in
// character, our emulator's frames (LZ4 and plain JSON) decoded and encoded without allocating, and the
// listener's and emulator's rows. Drops: rokoko_drops_test.cc; restarts and actors: rokoko_streams_test.cc.
// No public capture of Studio's stream exists to test against (docs/suits.md).
#include <malloc.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "allocation_counter.h"
#include "protocols/registry/listeners.h"
#include "protocols/rokoko/payload.h"
#include "rig/name_families.h"
#include "rokoko_harness.h"

namespace animera {
namespace {

using namespace rokoko_harness;

TEST(Rokoko, AHandBuiltTPoseIsTheRestPoseAndABentElbowBendsOnlyTheElbow) {
  rokoko::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, HandBuilt("Anna", 12.5));
  ASSERT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.announcements.size(), 1u);
  EXPECT_EQ(sink.announcements[0].stream, "rokoko:Anna");
  EXPECT_EQ(sink.skeletons[0], RokokoSkeleton());
  ASSERT_EQ(sink.poses.size(), 1u);
  const RecordingSink::Pose& rest = sink.poses[0];
  EXPECT_EQ(rest.stream, "rokoko:Anna");
  EXPECT_EQ(rest.sequence, 0u);
  EXPECT_EQ(rest.capture_time_ns, 12'500'000'000u);
  EXPECT_EQ(rest.root, Vec3(0.1f, 0.97f, -0.2f));
  ASSERT_EQ(rest.rotations.size(), kRokokoJoints);
  for (size_t j = 0; j < kRokokoJoints; ++j) {
    EXPECT_TRUE(test::RotationNear(rest.rotations[j], RokokoSkeleton()[j].rest_rotation, 1e-6)) << RokokoSkeleton()[j].name;
  }
  // The forearm and hand turned 90 degrees about the vertical: the elbow bends 90, the wrist not at all.
  const glm::dquat turn = glm::angleAxis(kPi / 2, glm::dvec3(0, 1, 0));
  Feed(decoder, sink,
       HandBuilt("Anna", 12.5 + 1.0 / 60, {{"leftLowerArm", turn * Row(kBodyTPose[7])}, {"leftHand", turn * Row(kBodyTPose[8])}}));
  ASSERT_EQ(sink.poses.size(), 2u);
  const RecordingSink::Pose& bent = sink.poses[1];
  EXPECT_EQ(bent.sequence, 1u);
  EXPECT_EQ(bent.session, rest.session);
  const int elbow = RokokoSkeleton().Find("leftLowerArm");
  for (size_t j = 0; j < kRokokoJoints; ++j) {
    const double angle = AngleBetween(bent.rotations[j], RokokoSkeleton()[j].rest_rotation);
    EXPECT_NEAR(angle, static_cast<int>(j) == elbow ? kPi / 2 : 0.0, 1e-5) << RokokoSkeleton()[j].name;
  }
  // Without gloves the fingers are not sent: they hold their rest pose, carried by the hand.
  for (size_t j = kRokokoLeftHandFirst; j < kRokokoJoints; ++j) {
    EXPECT_TRUE(test::RotationNear(bent.rotations[j], RokokoSkeleton()[j].rest_rotation, 1e-6)) << RokokoSkeleton()[j].name;
  }
}

// --- The built-in character ------------------------------------------------------------------------

TEST(Rokoko, TheBuiltInCharacterIsStudiosActorInTheSmartsuitTPose) {
  const Skeleton& s = RokokoSkeleton();
  ASSERT_EQ(s.size(), kRokokoJoints);
  EXPECT_EQ(s.name(), "rokoko");
  EXPECT_EQ(s.axes(), kUnityAxes);
  for (size_t j = 0; j < kRokokoBodyJoints; ++j) EXPECT_EQ(s[j].name, kBodyTPose[j].joint);
  EXPECT_EQ(s[kRokokoLeftHandFirst].name, "leftThumbProximal");
  EXPECT_EQ(s[kRokokoRightHandFirst + kRokokoHandJoints - 1].name, "rightLittleDistal");
  const RestPose rest = ComputeRestPose(s);
  // The rest pose's world rotations are the table's.
  for (size_t j = 0; j < kRokokoBodyJoints; ++j) EXPECT_TRUE(test::RotationNear(rest.world_rotation[j], Row(kBodyTPose[j]), 1e-6)) << s[j].name;
  EXPECT_TRUE(test::RotationNear(rest.world_rotation[s.Find("leftThumbProximal")],
                                 glm::normalize(glm::dquat(-0.092, -0.561, -0.701, 0.430)), 1e-6));
  EXPECT_TRUE(test::RotationNear(rest.world_rotation[s.Find("rightRingMedial")], glm::dquat(0.5, 0.5, -0.5, 0.5), 1e-6));
  // Every bone runs along its joint's local -Y, as in Studio's T-pose (feet and toes within 30 degrees).
  size_t checked = 0, tips = 0;
  for (size_t j = 1; j < s.size(); ++j) {
    std::vector<size_t> children;
    for (size_t c = 0; c < s.size(); ++c) {
      if (s[c].parent == static_cast<int>(j)) children.push_back(c);
    }
    tips += s[j].end_site ? 1 : 0;
    if (children.size() + (s[j].end_site ? 1 : 0) != 1) continue;
    const Vec3 bone = children.empty() ? *s[j].end_site : s[children[0]].offset;
    const double angle = std::acos(glm::dot(glm::normalize(glm::dvec3(bone)), glm::dvec3(0, -1, 0)));
    EXPECT_LT(angle, 30 * kPi / 180) << s[j].name;
    ++checked;
  }
  EXPECT_EQ(checked, 47u);  // all but the hip, and the chest and the hands, which have several children
  EXPECT_EQ(tips, 13u);     // the head's top, the toes' ends, the fingers' tips
  // An adult 1.75 m tall, the hip joint at 0.95, left at -X, mirror-symmetric.
  EXPECT_NEAR(rest.world_position[0].y, 0.95, 1e-6);
  const int head = s.Find("head");
  EXPECT_NEAR((rest.world_position[head] + rest.world_rotation[head] * glm::dvec3(*s[head].end_site)).y, 1.75, 1e-6);
  for (size_t j = 0; j < s.size(); ++j) {
    if (s[j].name.rfind("left", 0) != 0) continue;
    const int mirror = s.Find("right" + s[j].name.substr(4));
    ASSERT_GE(mirror, 0) << s[j].name;
    EXPECT_LT(rest.world_position[j].x, 0) << s[j].name;
    EXPECT_NEAR(rest.world_position[j].x, -rest.world_position[mirror].x, 1e-6) << s[j].name;
    EXPECT_NEAR(rest.world_position[j].y, rest.world_position[mirror].y, 1e-6) << s[j].name;
    EXPECT_NEAR(rest.world_position[j].z, rest.world_position[mirror].z, 1e-6) << s[j].name;
  }
  // Its family knows every joint; the chest, the shoulders' parent, plays the chest's role.
  EXPECT_EQ(DetectFamily(s).family, FindFamily("rokoko"));
  EXPECT_EQ(DetectFamily(s).matched, kRokokoJoints);
  EXPECT_EQ(RoleOfName(*FindFamily("rokoko"), "chest"), Role::kChest);
}

// --- Our emulator's frames ---------------------------------------------------------------------------

TEST(Rokoko, EmulatedFramesCarryTheirRotationsLz4AndPlain) {
  for (const bool lz4 : {true, false}) {
    emulators::RokokoScene scene;
    scene.lz4 = lz4;
    Studio studio(scene);
    rokoko::Decoder decoder;
    RecordingSink sink;
    const std::vector<Quat> pose = Bent();
    const std::vector<uint8_t> bytes = studio.Frame(41, pose, Vec3(0.5f, 0.9f, -2.0f));
    EXPECT_EQ(rokoko::Payload::IsLz4Frame(bytes), lz4);
    if (!lz4) {
      EXPECT_EQ(bytes.front(), '{');
    }
    Feed(decoder, sink, bytes);
    Feed(decoder, sink, studio.Frame(42, Bent(0.5f)));
    ASSERT_EQ(sink.total_drops(), 0u);
    ASSERT_EQ(sink.announcements.size(), 1u);
    EXPECT_EQ(sink.announcements[0].stream, "rokoko:Performer");
    EXPECT_EQ(sink.skeletons[0], RokokoSkeleton());
    ASSERT_EQ(sink.poses.size(), 2u);
    for (size_t j = 0; j < kRokokoJoints; ++j) {
      EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[j], pose[j], 1e-6)) << RokokoSkeleton()[j].name;
    }
    EXPECT_EQ(sink.poses[0].root, Vec3(0.5f, 0.9f, -2.0f));
    EXPECT_EQ(sink.poses[0].capture_time_ns, 41u * 16'666'667);
    EXPECT_EQ(sink.poses[1].sequence, sink.poses[0].sequence + 1);
    EXPECT_EQ(sink.poses[1].session, sink.poses[0].session);
  }
}

TEST(Rokoko, DecodingAFrameAllocatesNothing) {
  for (const bool lz4 : {true, false}) {
    emulators::RokokoScene scene;
    scene.lz4 = lz4;
    scene.more_actors = {"Second"};
    Studio studio(scene);
    std::vector<std::vector<uint8_t>> frames;
    for (uint64_t k = 0; k < 100; ++k) frames.push_back(studio.Frame(k, Bent(static_cast<float>(k % 7) * 0.1f)));
    if (lz4) {
      // LZ4 frames in 4 MiB linked blocks, the largest LZ4 has, and with 300 KiB of text: each size
      // allocates the first time it comes (frames 1 and 2), and never again (frames 100 and 101).
      emulators::RokokoScene plain_scene = Plain();
      plain_scene.more_actors = {"Second"};
      Studio plain(plain_scene);
      const auto largest = [&](uint64_t k) {
        const std::vector<uint8_t> text = plain.Frame(k, Rest());
        return Lz4(std::string_view(reinterpret_cast<const char*>(text.data()), text.size()), true);
      };
      const auto longest = [&](uint64_t k) { return Lz4(Padded(plain.Frame(k, Rest()), 300'000)); };
      frames[1] = largest(1);
      ASSERT_EQ(frames[1][5] >> 4, 7);  // the block descriptor: 4 MiB
      frames[2] = longest(2);
      frames.push_back(largest(100));
      frames.push_back(longest(101));
    }
    rokoko::Decoder decoder;
    RecordingSink first;
    for (size_t k = 0; k < (lz4 ? 3u : 1u); ++k) {
      Datagram d{frames[k], net::Endpoint::LoopbackV4(50000), 1'000'000 + k, false, 0};
      decoder.Decode(d, first);
    }
    ASSERT_EQ(first.total_drops(), 0u);
    ASSERT_EQ(first.poses.size(), lz4 ? 6u : 2u);
    struct CountingSink final : IngressSink {
      uint64_t poses = 0, drops = 0;
      void OnPose(SourcePose&, const Datagram&) override { ++poses; }
      void OnSkeleton(const SkeletonAnnouncement&, const Datagram&) override {}
      void OnControl(const ControlRequest&, const Datagram&) override {}
      void OnDrop(DropReason) override { ++drops; }
    } counting;
    std::vector<Datagram> datagrams;
    for (size_t k = lz4 ? 3 : 1; k < frames.size(); ++k) {
      datagrams.push_back({frames[k], net::Endpoint::LoopbackV4(50000), 2'000'000 + k, false, 0});
    }
    // operator new is counted; liblz4 allocates with malloc, which the C heap's totals show.
    const struct mallinfo2 heap_before = mallinfo2();
    const uint64_t before = test::Allocations();
    for (Datagram& d : datagrams) decoder.Decode(d, counting);
    EXPECT_EQ(test::Allocations(), before);
    const struct mallinfo2 heap_after = mallinfo2();
    EXPECT_EQ(heap_after.uordblks, heap_before.uordblks);
    EXPECT_EQ(heap_after.hblkhd, heap_before.hblkhd);
    EXPECT_EQ(counting.poses, 2 * datagrams.size());
    EXPECT_EQ(counting.drops, 0u);
  }
}

TEST(Rokoko, EncodingAFrameAllocatesNothingOnceTheBuffersHaveGrown) {
  emulators::RokokoScene scene;
  scene.more_actors = {"Second"};
  scene.face = true;
  scene.props = 2;
  Studio studio(scene);
  const std::vector<Quat> pose = Bent();
  for (uint64_t k = 0; k < 3; ++k) studio.Frame(k, pose);
  const uint64_t before = test::Allocations();
  for (uint64_t k = 3; k < 50; ++k) {
    studio.out.Clear();
    studio.emulator->Encode({pose, Vec3(0.0f, 0.95f, 0.0f), k, k * 16'666'667}, studio.out);
  }
  EXPECT_EQ(test::Allocations(), before);
  EXPECT_EQ(studio.out.size(), 1u);
}

// --- The listener row and the emulator's row ---------------------------------------------------------

TEST(Rokoko, TheListenerTakesItsSettingsAndRefusesBadOnes) {
  const ListenerKind& kind = *FindListenerKind("rokoko").value();
  EXPECT_EQ(kind.flag, "rokoko-in");
  EXPECT_EQ(kind.default_port, 14043);
  EXPECT_FALSE(kind.on_by_default);
  EXPECT_FALSE(kind.keyed);
  ListenerSettings settings;
  EXPECT_TRUE(kind.make(settings).ok());
  settings.options = {{"max_actors", "4"}, {"actor_timeout", "2.5"}};
  EXPECT_TRUE(kind.make(settings).ok());
  for (const auto& [name, value] :
       std::vector<std::pair<std::string, std::string>>{{"max_actors", "0"}, {"max_actors", "2.5"}, {"max_actors", "many"},
                                                        {"max_actors", "1000"}, {"actor_timeout", "0"}, {"actor_timeout", "-1"},
                                                        {"actor_timeout", "1s"}}) {
    settings.options = {{name, value}};
    const auto made = kind.make(settings);
    ASSERT_FALSE(made.ok()) << name << " " << value;
    EXPECT_NE(made.message().find(name), std::string::npos) << made.message();
  }
}

TEST(Rokoko, TheEmulatorTakesOnlyStudiosSkeletons) {
  emulators::Actor actor;
  const Skeleton& built_in = RokokoSkeleton();
  EXPECT_TRUE(emulators::MakeRokoko(built_in, actor).ok());
  // A body without fingers: meta says no gloves.
  SkeletonBuilder body("body");
  body.SetAxes(kUnityAxes);
  for (size_t j = 0; j < kRokokoBodyJoints; ++j) body.Add(built_in[j]);
  Result<std::unique_ptr<emulators::Emulator>> suit = emulators::MakeRokokoJson(body.Build().value(), actor);
  ASSERT_TRUE(suit.ok()) << suit.message();
  emulators::Datagrams out;
  const std::vector<Quat> rest = Rest();
  (*suit)->Encode({std::vector<Quat>(rest.begin(), rest.begin() + kRokokoBodyJoints), Vec3(0.0f, 0.95f, 0.0f), 0, 0}, out);
  const std::string json(out[0].begin(), out[0].end());
  EXPECT_NE(json.find("\"hasGloves\":false"), std::string::npos);
  EXPECT_NE(json.find("\"leftToeEnd\""), std::string::npos);
  EXPECT_EQ(json.find("\"leftThumbProximal\""), std::string::npos);
  rokoko::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, json);
  EXPECT_EQ(sink.poses.size(), 1u);
  // Skeletons Studio does not stream.
  SkeletonBuilder other("other");
  other.SetAxes(kUnityAxes);
  other.Add("Hips", "", Vec3(0.0f, 1.0f, 0.0f));
  EXPECT_FALSE(emulators::MakeRokoko(other.Build().value(), actor).ok());
  SkeletonBuilder centimetres("centimetres");
  centimetres.Add("hip", "", Vec3(0.0f, 95.0f, 0.0f));
  EXPECT_FALSE(emulators::MakeRokoko(centimetres.Build().value(), actor).ok());
}

}  // namespace
}  // namespace animera
