// SPDX-License-Identifier: MIT
//
// The Axis Neuron decoder's frames (axis_harness.h): built from a public Axis Neuron BVH export (no
// recorded broadcast datagram is public), our emulator's datagrams in every form, hand-built frames with
// hand-checked rotations, and a decode that allocates nothing. (axis_datagrams_test.cc has the drop
// reasons and split frames, axis_streams_test.cc restarts, avatars and the listener's settings.)
#include <fstream>
#include <string>
#include <vector>

#include "allocation_counter.h"
#include "io/bvh.h"
#include "io/formats.h"
#include "axis_harness.h"

namespace animera {
namespace {

using namespace axis_harness;

// The MOTION lines of the public export, as it writes them.
std::vector<std::string> ExportFrames() {
  std::ifstream in(test::TestData("axis/test.bvh"));
  std::vector<std::string> lines;
  bool motion = false;
  for (std::string line; std::getline(in, line);) {
    if (motion && !line.empty() && line.find_first_not_of(" \r") != std::string::npos) lines.push_back(line);
    if (line.rfind("Frame Time:", 0) == 0) motion = true;
  }
  return lines;
}

TEST(Axis, ThePublicExportHasTheBuiltInSkeleton) {
  const BvhFile file = LoadBvh(test::TestData("axis/test.bvh")).value();
  const Skeleton& want = AxisSkeleton();
  ASSERT_EQ(file.skeleton.size(), kAxisBones);
  EXPECT_EQ(file.skeleton.axes(), want.axes());
  for (size_t j = 0; j < want.size(); ++j) {
    EXPECT_EQ(file.skeleton[j].name, want[j].name) << j;
    EXPECT_EQ(file.skeleton[j].parent, want[j].parent) << want[j].name;
    EXPECT_EQ(file.skeleton[j].offset, want[j].offset) << want[j].name;
    EXPECT_EQ(file.skeleton[j].end_site, want[j].end_site) << want[j].name;
  }
  // The built-in character is that skeleton, named "axis".
  const Skeleton builtin = LoadCharacter("axis", SkeletonOnly()).value().skeleton;
  EXPECT_EQ(builtin, want);
  EXPECT_EQ(builtin.name(), "axis");
  EXPECT_EQ(builtin.joints(), file.skeleton.joints());
}

// The export's frames are the values a broadcast with displacement carries: sent as the string form
// (the file's own text) and as the binary form, they decode to the rotations our BVH reader reads from
// the file's "Yrotation Xrotation Zrotation" channels.
TEST(Axis, ThePublicExportsFramesDecodeAsItsBvhReads) {
  const BvhFile file = LoadBvh(test::TestData("axis/test.bvh")).value();
  const std::vector<std::string> lines = ExportFrames();
  ASSERT_EQ(lines.size(), 2u);
  ASSERT_EQ(file.motion.frame_count(), 2u);
  axis::Decoder decoder;
  RecordingSink sink;
  for (size_t f = 0; f < lines.size(); ++f) {
    Feed(decoder, sink, "0 Avatar00 " + lines[f] + " ||\r\n", 50000, kSecond + f);  // the export's own text
    std::vector<float> values;
    std::istringstream in(lines[f]);
    for (float v; in >> v;) values.push_back(v);
    ASSERT_EQ(values.size(), 354u);
    Header h;
    h.displacement = true;
    h.frame = static_cast<uint32_t>(f);
    Feed(decoder, sink, Binary(h, values), 50000, kSecond + f);
  }
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.poses.size(), 4u);
  for (size_t p = 0; p < sink.poses.size(); ++p) {
    const size_t f = p / 2;
    const RecordingSink::Pose& pose = sink.poses[p];
    EXPECT_EQ(pose.stream, "axis:Avatar00");
    ASSERT_EQ(pose.rotations.size(), kAxisBones);
    for (size_t j = 0; j < kAxisBones; ++j) {
      EXPECT_TRUE(test::RotationNear(pose.rotations[j], file.motion.Frame(f)[j], 1e-6)) << "frame " << f << ", " << AxisSkeleton()[j].name;
    }
    EXPECT_LT(glm::length(pose.root - file.motion.root_positions[f]), 1e-4f);
  }
  // The first frame's Hips, exactly as written: -8.964398 108.673515 16.348038.
  EXPECT_NEAR(sink.poses[0].root.x, -8.964398, 1e-5);
  EXPECT_NEAR(sink.poses[0].root.y, 108.673515, 1e-4);
  EXPECT_NEAR(sink.poses[0].root.z, 16.348038, 1e-5);
  // Text and binary are two forms of one avatar: the form's change is a new session.
  EXPECT_NE(sink.poses[1].session, sink.poses[0].session);
}

TEST(Axis, EmulatedFramesCarryTheirPoseAndTheBuiltInSkeleton) {
  Emulated neuron;
  axis::Decoder decoder;
  RecordingSink sink;
  const std::vector<Quat> pose = SomePose();
  Feed(decoder, sink, neuron.One(41, pose, Vec3(12.5f, 98.0f, -40.0f)));
  EXPECT_EQ(sink.total_drops(), 0u);
  ASSERT_EQ(sink.announcements.size(), 1u);
  EXPECT_EQ(sink.announcements[0].stream, "axis:Performer");
  EXPECT_EQ(sink.skeletons[0], AxisSkeleton());
  EXPECT_EQ(sink.skeletons[0], LoadCharacter("axis", SkeletonOnly()).value().skeleton);
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_EQ(sink.poses[0].stream, "axis:Performer");
  EXPECT_EQ(sink.poses[0].session, sink.announcements[0].session);
  EXPECT_EQ(sink.poses[0].sequence, 41u);  // the v11 header's frame number
  EXPECT_EQ(sink.poses[0].capture_time_ns, 0u);
  EXPECT_EQ(sink.poses[0].root, Vec3(12.5f, 98.0f, -40.0f));
  for (size_t j = 0; j < kAxisBones; ++j) EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[j], pose[j], 1e-5)) << j;
  // The skeleton is announced once per session, and again each second, with the same fingerprint.
  Feed(decoder, sink, neuron.One(42, pose), 50000, kSecond + kSecond / 2);
  EXPECT_EQ(sink.announcements.size(), 1u);
  Feed(decoder, sink, neuron.One(43, pose), 50000, 2 * kSecond + 1);
  ASSERT_EQ(sink.announcements.size(), 2u);
  EXPECT_EQ(sink.announcements[1].fingerprint, sink.announcements[0].fingerprint);
  EXPECT_EQ(sink.poses.size(), 3u);
  EXPECT_NE(decoder.Summary().find("axis avatar 3 from 127.0.0.1: stream axis:Performer, 3 frames, binary (v11 header), with displacement\n"),
            std::string::npos)
      << decoder.Summary();
}

// Both headers, the string form, with and without displacement and the reference bone, whole or split
// as macOS splits them: every one decodes to the same pose.
TEST(Axis, EveryFormAndLayoutDecodesTheSamePose) {
  using Options = emulators::AxisOptions;
  const std::vector<Quat> pose = SomePose(0.7f);
  const Vec3 root(-20.0f, 101.25f, 33.0f);
  size_t cases = 0;
  for (const Options::Form form : {Options::Form::kBinary, Options::Form::kText}) {
    for (const Options::Header header : {Options::Header::kV11, Options::Header::kSdk}) {
      if (form == Options::Form::kText && header == Options::Header::kSdk) continue;
      for (const bool displacement : {false, true}) {
        for (const bool reference : {false, true}) {
          for (const size_t split : {size_t{0}, size_t{1024}}) {
            Options options;
            options.form = form, options.header = header, options.displacement = displacement, options.reference = reference;
            options.split_at = split;
            Emulated neuron(options);
            const std::vector<std::vector<uint8_t>> pieces = neuron.Frame(7, pose, root);
            const std::string what = std::string(form == Options::Form::kText ? "text" : header == Options::Header::kV11 ? "v11" : "sdk") +
                                     (displacement ? " displacement" : "") + (reference ? " reference" : "") +
                                     (split ? " split" : "");
            const size_t count = (reference ? 6 : 0) + (displacement ? 6 * kAxisBones : 3 + 3 * kAxisBones);
            EXPECT_TRUE(count == 180 || count == 186 || count == 354 || count == 360);
            if (form == Options::Form::kBinary && split == 0) {
              EXPECT_EQ(pieces[0].size(), 64 + 4 * count) << what;
            }
            for (const auto& piece : pieces) EXPECT_LE(piece.size(), split == 0 ? kMaxDatagram : split) << what;
            axis::Decoder decoder;
            RecordingSink sink;
            for (size_t i = 0; i < pieces.size(); ++i) {
              Feed(decoder, sink, pieces[i]);
              // Nothing yet until the frame's last datagram.
              EXPECT_EQ(sink.poses.size(), i + 1 == pieces.size() ? 1u : 0u) << what << ", piece " << i;
            }
            EXPECT_EQ(sink.total_drops(), 0u) << what;
            ASSERT_EQ(sink.poses.size(), 1u) << what;
            EXPECT_EQ(sink.poses[0].stream, "axis:Performer") << what;
            EXPECT_EQ(sink.poses[0].sequence, form == Options::Form::kBinary && header == Options::Header::kV11 ? 7u : 1u) << what;
            EXPECT_LT(glm::length(sink.poses[0].root - root), 1e-4f) << what;
            for (size_t j = 0; j < kAxisBones; ++j) EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[j], pose[j], 1e-5)) << what << " " << j;
            EXPECT_NE(decoder.Summary().find(displacement ? "with displacement" : "without displacement"), std::string::npos) << what;
            ++cases;
          }
        }
      }
    }
  }
  EXPECT_EQ(cases, 24u);
}

// Rotation floats are Y, X, Z degrees composed R = Ry Rx Rz, positions centimetres.
TEST(Axis, RotationsAreYXZDegreesInBvhOrder) {
  const size_t arm = 14;  // RightArm
  ASSERT_EQ(AxisSkeleton()[arm].name, "RightArm");
  const auto decode = [&](std::array<float, 3> yxz) {
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, Binary(Header{}, Rotations(Vec3(1, 2, 3), arm, yxz)));
    EXPECT_EQ(sink.poses.size(), 1u);
    return sink.poses.empty() ? Quat{} : sink.poses[0].rotations[arm];
  };
  const Quat y90 = decode({90, 0, 0}), x90 = decode({0, 90, 0}), z90 = decode({0, 0, 90});
  EXPECT_TRUE(test::RotationNear(y90, FromGlm(glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0))), 1e-6));
  EXPECT_TRUE(test::RotationNear(x90, FromGlm(glm::angleAxis(glm::radians(90.0f), glm::vec3(1, 0, 0))), 1e-6));
  EXPECT_TRUE(test::RotationNear(z90, FromGlm(glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 0, 1))), 1e-6));
  // Ry(90) Rx(90) takes +Z to -Y (Rx first: +Z to -Y, which Ry keeps); Rx Ry would give +X.
  const Vec3 z = Rotate(decode({90, 90, 0}), Vec3(0, 0, 1));
  EXPECT_LT(glm::length(z - Vec3(0, -1, 0)), 1e-6f) << z.x << " " << z.y << " " << z.z;
  // Without displacement the first three floats are the Hips' position: the root motion.
  axis::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, Binary(Header{}, Rotations(Vec3(1.5f, 102.0f, -7.0f))));
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_EQ(sink.poses[0].root, Vec3(1.5f, 102.0f, -7.0f));
  for (const Quat& q : sink.poses[0].rotations) EXPECT_EQ(q, kIdentityQuat);
}

// The reference bone's six floats come first; it is the Hips' parent.
TEST(Axis, TheReferenceBoneIsComposedIntoTheRoot) {
  std::vector<float> values = {10, 0, 0, 90, 0, 0};  // at +10 X, turned 90 degrees about Y
  const std::vector<float> rest = Rotations(Vec3(0, 100, 5));
  values.insert(values.end(), rest.begin(), rest.end());
  ASSERT_EQ(values.size(), 186u);
  Header h;
  h.reference = true;
  axis::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, Binary(h, values));
  ASSERT_EQ(sink.poses.size(), 1u);
  // Ry(90) takes (0, 100, 5) to (5, 100, 0).
  EXPECT_LT(glm::length(sink.poses[0].root - Vec3(15, 100, 0)), 1e-4f);
  EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[0], FromGlm(glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0))), 1e-6));
  EXPECT_EQ(sink.poses[0].rotations[1], kIdentityQuat);
}

// With displacement, the bones' own positions are sent too; the skeleton's offsets stay the stream's.
TEST(Axis, TheBonesPositionsOtherThanTheHipsAreNotUsed) {
  std::vector<float> values(354, 999.0f);
  for (size_t j = 0; j < kAxisBones; ++j) values[6 * j + 3] = values[6 * j + 4] = values[6 * j + 5] = 0.0f;
  values[0] = 1, values[1] = 2, values[2] = 3;
  Header h;
  h.displacement = true;
  axis::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, Binary(h, values));
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_EQ(sink.poses[0].root, Vec3(1, 2, 3));
  for (const Quat& q : sink.poses[0].rotations) EXPECT_EQ(q, kIdentityQuat);
  ASSERT_EQ(sink.skeletons.size(), 1u);
  EXPECT_EQ(sink.skeletons[0], AxisSkeleton());
}

TEST(Axis, DecodingAFrameAllocatesNothing) {
  struct CountingSink final : IngressSink {
    uint64_t poses = 0, other = 0;
    void OnPose(SourcePose&, const Datagram&) override { ++poses; }
    void OnSkeleton(const SkeletonAnnouncement&, const Datagram&) override { ++other; }
    void OnControl(const ControlRequest&, const Datagram&) override { ++other; }
    void OnDrop(DropReason) override { ++other; }
  };
  emulators::AxisOptions text, split;
  text.form = emulators::AxisOptions::Form::kText;
  split.split_at = 1024;
  for (const emulators::AxisOptions& options : {emulators::AxisOptions{}, text, split}) {
    Emulated neuron(options);
    axis::Decoder decoder;
    CountingSink counting;
    std::vector<std::vector<std::vector<uint8_t>>> frames;
    for (uint64_t f = 0; f < 100; ++f) frames.push_back(neuron.Frame(f, SomePose(0.01f * static_cast<float>(f)), Vec3(0, 90, 0)));
    const auto feed = [&](std::vector<uint8_t>& bytes, uint64_t now) {
      Datagram d{bytes, net::Endpoint::LoopbackV4(50000), now, false, 0};
      decoder.Decode(d, counting);
      decoder.EndBatch(counting);
    };
    for (auto& piece : frames[0]) feed(piece, kSecond);  // the avatar's first frame makes its room
    const uint64_t before = test::Allocations();
    for (size_t f = 1; f < frames.size(); ++f) {
      for (auto& piece : frames[f]) feed(piece, kSecond + f * 1'000'000);
    }
    EXPECT_EQ(test::Allocations(), before);
    EXPECT_EQ(counting.poses, 100u);
    EXPECT_EQ(counting.other, 1u);  // the first frame's announcement
  }
}

}  // namespace
}  // namespace animera
