// SPDX-License-Identifier: MIT
//
// The Rokoko Studio decoder: frames written by hand and by our emulator (LZ4 and plain JSON), the
// built-in character, every drop reason, restarts, actors coming and going, two actors at once. No
// public capture of Studio's stream exists to test against (docs/suits.md).
#include <malloc.h>

#include <lz4frame.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "emulators/rokoko.h"
#include "protocols/registry/listeners.h"
#include "protocols/rokoko/decoder.h"
#include "protocols/rokoko/lz4_frame.h"
#include "protocols/rokoko/payload.h"
#include "recording_sink.h"
#include "rig/name_families.h"
#include "rig/rokoko_skeleton.h"
#include "test_support.h"

namespace animera {
namespace {

using test::RecordingSink;

constexpr double kPi = 3.14159265358979323846;

void Feed(rokoko::Decoder& decoder, IngressSink& sink, std::vector<uint8_t> bytes, uint64_t now_ns = 1'000'000,
          uint16_t port = 50000, bool truncated = false) {
  Datagram d{bytes, net::Endpoint::LoopbackV4(port), now_ns, truncated, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}
void Feed(rokoko::Decoder& decoder, IngressSink& sink, const std::string& text, uint64_t now_ns = 1'000'000, uint16_t port = 50000) {
  Feed(decoder, sink, std::vector<uint8_t>(text.begin(), text.end()), now_ns, port);
}

// The only reason `sink` counted, or kNone (and a failure) when it counted other than one drop.
DropReason OnlyDrop(const RecordingSink& sink) {
  EXPECT_EQ(sink.total_drops(), 1u);
  for (size_t r = 0; r < sink.drops.size(); ++r) {
    if (sink.drops[r] > 0) return static_cast<DropReason>(r);
  }
  return DropReason::kNone;
}

Quat Normalize(Quat q) { return FromGlm(glm::normalize(ToGlm(q))); }

// Local rotations that bend every joint a little, differently.
std::vector<Quat> Bent(float amount = 1.0f) {
  std::vector<Quat> rotations(kRokokoJoints);
  const Skeleton& s = RokokoSkeleton();
  for (size_t j = 0; j < rotations.size(); ++j) {
    const float f = amount * static_cast<float>(j + 1);
    const Quat bend = Normalize(Quat{0.03f * f, -0.02f * f, 0.05f, 1.0f});
    rotations[j] = s[j].rest_rotation * bend;
  }
  return rotations;
}

std::vector<Quat> Rest() {
  std::vector<Quat> rotations;
  for (const Joint& j : RokokoSkeleton().joints()) rotations.push_back(j.rest_rotation);
  return rotations;
}

// Our emulated Studio: one datagram per frame, 60 frames a second.
struct Studio {
  std::unique_ptr<emulators::Emulator> emulator;
  emulators::Datagrams out;
  explicit Studio(emulators::RokokoScene scene = {}, const std::string& name = "Performer") {
    emulators::Actor actor;
    actor.name = name;
    emulator = emulators::MakeRokokoScene(RokokoSkeleton(), actor, scene).value();
  }
  std::vector<uint8_t> Frame(uint64_t index, const std::vector<Quat>& rotations, Vec3 root = Vec3(0.0f, 0.95f, 0.0f)) {
    out.Clear();
    emulator->Encode({rotations, root, index, index * 16'666'667}, out);
    EXPECT_EQ(out.size(), 1u);
    return {out[0].begin(), out[0].end()};
  }
  std::string Json(uint64_t index, const std::vector<Quat>& rotations, Vec3 root = Vec3(0.0f, 0.95f, 0.0f)) {
    const std::vector<uint8_t> bytes = Frame(index, rotations, root);
    return {bytes.begin(), bytes.end()};
  }
};
emulators::RokokoScene Plain() {
  emulators::RokokoScene scene;
  scene.lz4 = false;
  return scene;
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::vector<uint8_t> Lz4(std::string_view text, bool largest = false, int flags = 0);

// --- Frames written by hand -------------------------------------------------------------------------

// Studio's Smartsuit T-pose for the body, as Rokoko's table gives it (x, y, z, w).
struct TableRow {
  const char* joint;
  double x, y, z, w;
};
const TableRow kBodyTPose[] = {
    {"hip", 0, 0, 0, 1},
    {"spine", 0, 0, 1, 0},
    {"chest", 0, 0, 1, 0},
    {"neck", 0, 0, 1, 0},
    {"head", 0, 0, 1, 0},
    {"leftShoulder", 0, 0, 0.707, -0.707},
    {"leftUpperArm", -0.5, -0.5, 0.5, -0.5},
    {"leftLowerArm", -0.5, -0.5, 0.5, -0.5},
    {"leftHand", -0.5, -0.5, 0.5, -0.5},
    {"rightShoulder", 0, 0, 0.707, 0.707},
    {"rightUpperArm", 0.5, -0.5, 0.5, 0.5},
    {"rightLowerArm", 0.5, -0.5, 0.5, 0.5},
    {"rightHand", 0.5, -0.5, 0.5, 0.5},
    {"leftUpLeg", 0, 0.707, 0, 0.707},
    {"leftLeg", 0, 0.707, 0, 0.707},
    {"leftFoot", 0, 0.707, -0.707, 0},
    {"leftToe", 0, 0.707, -0.707, 0},
    {"rightUpLeg", 0, -0.707, 0, 0.707},
    {"rightLeg", 0, -0.707, 0, 0.707},
    {"rightFoot", 0, -0.707, 0.707, 0},
    {"rightToe", 0, -0.707, 0.707, 0},
};

glm::dquat Row(const TableRow& r) { return glm::normalize(glm::dquat(r.w, r.x, r.y, r.z)); }

std::string Joint(const std::string& name, const glm::dquat& q, glm::dvec3 at = glm::dvec3(0.0)) {
  char text[400];
  std::snprintf(text, sizeof text, "\"%s\":{\"position\":{\"x\":%.9g,\"y\":%.9g,\"z\":%.9g},\"rotation\":{\"x\":%.9g,\"y\":%.9g,\"z\":%.9g,\"w\":%.9g}}",
                name.c_str(), at.x, at.y, at.z, q.x, q.y, q.z, q.w);
  return text;
}

// One actor's JSON v3 frame, the body standing in the T-pose unless `world` says otherwise.
std::string HandBuilt(const std::string& name, double timestamp, const std::vector<std::pair<std::string, glm::dquat>>& world = {},
                      const std::string& meta = R"("hasBody":true)", glm::dvec3 hip = glm::dvec3(0.1, 0.97, -0.2)) {
  std::string body;
  for (const TableRow& r : kBodyTPose) {
    glm::dquat q = Row(r);
    for (const auto& [joint, w] : world) q = joint == r.joint ? w : q;
    body += (body.empty() ? "" : ",") + Joint(r.joint, q, std::string(r.joint) == "hip" ? hip : glm::dvec3(0.0));
  }
  char head[200];
  std::snprintf(head, sizeof head, R"({"version":3,"fps":60,"scene":{"timestamp":%.9g,"actors":[)", timestamp);
  return std::string(head) + R"({"name":")" + name + R"(","color":[1,2,3],"meta":{)" + meta + R"(},"body":{)" + body +
         "}}],\"props\":[]}}";
}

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

// A frame's text made longer than a datagram's by spaces before its last brace.
std::string Padded(const std::vector<uint8_t>& json, size_t spaces) {
  std::string text(json.begin(), json.end());
  text.insert(text.size() - 1, spaces, ' ');
  return text;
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

// --- Drops -------------------------------------------------------------------------------------------

// An LZ4 frame of `text` written by liblz4; with `largest`, in 4 MiB linked blocks (the streaming
// functions keep the block size asked for, where LZ4F_compressFrame would shrink it to the text's);
// `flags`, FLG's bits: 0x20 independent blocks, 0x10 block checksums, 0x08 the content size, 0x04 the
// content checksum.
std::vector<uint8_t> Lz4(std::string_view text, bool largest, int flags) {
  LZ4F_preferences_t preferences{};
  if (largest) {
    preferences.frameInfo.blockSizeID = LZ4F_max4MB;
    preferences.frameInfo.blockMode = LZ4F_blockLinked;
  }
  if (flags & 0x20) preferences.frameInfo.blockMode = LZ4F_blockIndependent;
  if (flags & 0x10) preferences.frameInfo.blockChecksumFlag = LZ4F_blockChecksumEnabled;
  if (flags & 0x08) preferences.frameInfo.contentSize = text.size();
  if (flags & 0x04) preferences.frameInfo.contentChecksumFlag = LZ4F_contentChecksumEnabled;
  std::vector<uint8_t> frame(LZ4F_compressBound(text.size(), &preferences) + LZ4F_HEADER_SIZE_MAX);
  LZ4F_cctx* context = nullptr;
  EXPECT_FALSE(LZ4F_isError(LZ4F_createCompressionContext(&context, LZ4F_VERSION)));
  size_t at = LZ4F_compressBegin(context, frame.data(), frame.size(), &preferences);
  at += LZ4F_compressUpdate(context, frame.data() + at, frame.size() - at, text.data(), text.size(), nullptr);
  at += LZ4F_compressEnd(context, frame.data() + at, frame.size() - at, nullptr);
  LZ4F_freeCompressionContext(context);
  frame.resize(at);
  return frame;
}

TEST(Rokoko, Liblz4FramesOfEveryKindDecompress) {
  EXPECT_EQ(rokoko::XxHash32({}), 0x02CC5D05u);  // the empty input's, from xxHash's own tests
  Studio studio(Plain());
  const std::vector<uint8_t> json = studio.Frame(1, Bent());
  // 300 KiB of text: several 64 KiB blocks, linked or not, each with its checksum or not, and the
  // content's size and checksum (a 32-bit xxHash over the whole text: ours and liblz4's agree).
  const std::string text = Padded(json, 300'000);
  for (const bool largest : {false, true}) {
    for (const int flags : {0, 0x20, 0x10, 0x08, 0x04, 0x3C}) {
      rokoko::Decoder decoder;
      RecordingSink sink;
      Feed(decoder, sink, Lz4(text, largest, flags));
      EXPECT_EQ(sink.total_drops(), 0u) << "flags " << flags << (largest ? " in 4 MiB blocks" : "");
      ASSERT_EQ(sink.poses.size(), 1u);
      for (size_t j = 0; j < kRokokoJoints; ++j) EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[j], Bent()[j], 1e-6));
    }
  }
}

TEST(Rokoko, EachKindOfBadDatagramIsDroppedWithItsReason) {
  Studio studio(Plain());
  const std::string good = studio.Json(1, Rest());
  const auto drop = [](const std::vector<uint8_t>& bytes, bool truncated = false) {
    rokoko::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, bytes, 1'000'000, 50000, truncated);
    EXPECT_TRUE(sink.poses.empty());
    EXPECT_TRUE(sink.announcements.empty());
    return OnlyDrop(sink);
  };
  const auto text = [&](const std::string& json) { return drop(std::vector<uint8_t>(json.begin(), json.end())); };
  EXPECT_EQ(drop({}), DropReason::kEmpty);
  EXPECT_EQ(drop(std::vector<uint8_t>(good.begin(), good.end()), true), DropReason::kTooLarge);
  EXPECT_EQ(text("hello"), DropReason::kRokokoNotRokoko);
  EXPECT_EQ(text("[1, 2]"), DropReason::kRokokoNotRokoko);
  EXPECT_EQ(drop({'/', 'V', 'M', 'C', 0, 0, 0, 0}), DropReason::kRokokoNotRokoko);
  EXPECT_EQ(drop(Lz4("not json")), DropReason::kRokokoNotRokoko);
  // LZ4: cut short, with bytes after its end, or decompressing past the bound.
  const std::vector<uint8_t> frame = Lz4(good);
  EXPECT_EQ(drop(std::vector<uint8_t>(frame.begin(), frame.end() - 5)), DropReason::kRokokoLz4);
  std::vector<uint8_t> longer = frame;
  longer.push_back('x');
  EXPECT_EQ(drop(longer), DropReason::kRokokoLz4);
  EXPECT_EQ(drop(Lz4("{" + std::string(rokoko::kMaxText, ' ') + "}")), DropReason::kRokokoLz4);
  std::vector<uint8_t> corrupt = frame;
  corrupt[6] ^= 0xFF;  // the frame descriptor's checksum no longer matches
  EXPECT_EQ(drop(corrupt), DropReason::kRokokoLz4);
  corrupt = frame;
  corrupt[4] |= 0x01;  // a dictionary we do not have
  EXPECT_EQ(drop(corrupt), DropReason::kRokokoLz4);
  corrupt = frame;
  corrupt[frame.size() / 2] ^= 0x55;  // a block's bytes
  EXPECT_EQ(drop(corrupt), DropReason::kRokokoLz4);
  for (const bool block : {true, false}) {
    std::vector<uint8_t> checked = Lz4(good, false, block ? 0x10 : 0x04);
    checked[checked.size() - (block ? 9 : 1)] ^= 0x01;  // the block's checksum, or the content's
    EXPECT_EQ(drop(checked), DropReason::kRokokoLz4) << (block ? "block" : "content");
  }
  // JSON that does not parse.
  EXPECT_EQ(text(good.substr(0, good.size() / 2)), DropReason::kRokokoJson);
  EXPECT_EQ(text(good + " {}"), DropReason::kRokokoJson);
  EXPECT_EQ(text(Replace(good, "\"fps\":60", "\"fps\":6x0")), DropReason::kRokokoJson);
  EXPECT_EQ(text(Replace(good, "\"timestamp\":", "\"timestamp\":1e400,\"t\":")), DropReason::kRokokoJson);
  // Versions other than 3, and Studio 1's v2.5, which says 3 and carries trackers.
  EXPECT_EQ(text(Replace(good, "\"version\":3", "\"version\":2")), DropReason::kRokokoVersion);
  EXPECT_EQ(text(Replace(good, "\"version\":3", "\"version\":4")), DropReason::kRokokoVersion);
  EXPECT_EQ(text(Replace(good, "\"version\":3", "\"version\":\"3\"")), DropReason::kRokokoVersion);
  EXPECT_EQ(text(Replace(good, "\"version\":3", "\"versions\":3")), DropReason::kRokokoVersion);
  EXPECT_EQ(text(Replace(good, "\"version\":3", "\"version\":3,\"trackers\":[]")), DropReason::kRokokoVersion);
  EXPECT_EQ(drop(Lz4(R"({"version":2,"timestamp":0,"props":[],"trackers":[],"faces":[],"actors":[]})")), DropReason::kRokokoVersion);
  // Fields missing or of the wrong type.
  EXPECT_EQ(text(Replace(good, "\"scene\"", "\"stage\"")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"fps\":60", "\"fps\":\"60\"")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"timestamp\":", "\"time\":")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"name\":\"Performer\"", "\"name\":7")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"name\":\"Performer\",", "")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"meta\"", "\"metadata\"")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"hasBody\":true", "\"hasBody\":1")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"actors\":[", "\"actors\":[7,")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"props\":[]", "\"props\":{}")), DropReason::kRokokoLayout);
  const std::string hip = "\"hip\":{\"position\":{\"x\":0,\"y\":0.95,\"z\":0},\"rotation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}}";
  ASSERT_NE(good.find(hip), std::string::npos);
  EXPECT_EQ(text(Replace(good, hip, "\"hip\":{\"position\":{\"x\":0,\"y\":0.95,\"z\":0},\"rotation\":{\"x\":0,\"y\":0,\"z\":0}}")),
            DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, hip, "\"hip\":{\"rotation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}}")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, hip, "\"hip\":[0,0,0,1]")), DropReason::kRokokoLayout);
  // An actor's own faults: not finite for a float, not a unit rotation, joints missing or repeated.
  EXPECT_EQ(text(Replace(good, hip, "\"hip\":{\"position\":{\"x\":0,\"y\":1e39,\"z\":0},\"rotation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}}")),
            DropReason::kNonFinite);
  EXPECT_EQ(text(Replace(good, hip, "\"hip\":{\"position\":{\"x\":0,\"y\":0.95,\"z\":0},\"rotation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":2}}")),
            DropReason::kNotNormalized);
  EXPECT_EQ(text(Replace(good, hip + ",", "")), DropReason::kJointCountMismatch);
  EXPECT_EQ(text(Replace(good, hip, hip + "," + hip)), DropReason::kJointCountMismatch);
  EXPECT_EQ(text(HandBuilt("Nobody", 1, {}, R"("hasBody":false,"hasGloves":false,"hasFace":false)")), DropReason::kRokokoNoBody);
  EXPECT_EQ(text(HandBuilt("Gloved", 1, {}, R"("hasBody":true,"hasGloves":true,"hasLeftGlove":true)")), DropReason::kJointCountMismatch);
  EXPECT_EQ(text(Replace(good, "\"hipHeight\":", "\"hipHeight\":1e12,\"x\":")), DropReason::kBadSkeleton);
  EXPECT_EQ(text(Replace(good, "\"name\":\"Performer\"", "\"name\":\"" + std::string(300, 'P') + "\"")), DropReason::kStreamName);
}

TEST(Rokoko, FacesAndPropsAreIgnoredAndCountedAndTheBodyIsUsed) {
  emulators::RokokoScene scene = Plain();
  scene.face = true;
  scene.props = 2;
  Studio studio(scene);
  rokoko::Decoder decoder;
  RecordingSink sink;
  const std::string json = studio.Json(0, Rest());
  EXPECT_NE(json.find("\"jawOpen\":0"), std::string::npos);
  Feed(decoder, sink, json);
  EXPECT_EQ(sink.dropped(DropReason::kRokokoFace), 1u);
  EXPECT_EQ(sink.dropped(DropReason::kRokokoProp), 2u);
  EXPECT_EQ(sink.total_drops(), 3u);
  EXPECT_EQ(sink.poses.size(), 1u);
  // A scene with neither actors nor props gives nothing.
  RecordingSink empty;
  Feed(decoder, empty, std::string(R"({"version":3,"fps":60,"scene":{"timestamp":5,"actors":[],"props":[]}})"));
  EXPECT_EQ(empty.total_drops(), 0u);
  EXPECT_TRUE(empty.poses.empty());
  EXPECT_TRUE(empty.announcements.empty());
}

TEST(Rokoko, AnActorsOwnFaultDropsOnlyThatActorsFrame) {
  emulators::RokokoScene both = Plain();
  both.more_actors = {"Second"};
  Studio studio(both, "First");
  const std::string second_hip = "\"hip\":{\"position\":{\"x\":1,\"y\":0.95,\"z\":0},\"rotation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}},";
  rokoko::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, Replace(studio.Json(0, Rest()), second_hip, ""));
  EXPECT_EQ(OnlyDrop(sink), DropReason::kJointCountMismatch);
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_EQ(sink.poses[0].stream, "rokoko:First");
}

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
