// SPDX-License-Identifier: MIT
//
// The Axis Neuron decoder: frames built from a public Axis Neuron BVH export (no recorded broadcast
// datagram is public), our emulator's datagrams in every form, hand-built frames with hand-checked
// rotations, every drop reason, split frames, restarts, several avatars at once, and the listener's
// settings.
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "emulators/axis.h"
#include "io/bvh.h"
#include "math/euler.h"
#include "io/formats.h"
#include "protocols/axis/decoder.h"
#include "protocols/registry/listeners.h"
#include "recording_sink.h"
#include "rig/axis_skeleton.h"
#include "server/config.h"
#include "test_support.h"

namespace animera {
namespace {

using test::RecordingSink;

constexpr uint64_t kSecond = 1'000'000'000ull;

void Feed(IngressDecoder& decoder, RecordingSink& sink, std::vector<uint8_t> bytes, uint16_t port = 50000,
          uint64_t now_ns = kSecond, uint32_t host = 0) {
  net::Endpoint from = net::Endpoint::LoopbackV4(port);
  if (host != 0) from = net::Endpoint::Parse("10.0.0." + std::to_string(host), port).value();
  Datagram d{bytes, from, now_ns, false, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}

void Feed(IngressDecoder& decoder, RecordingSink& sink, const std::string& text, uint16_t port = 50000,
          uint64_t now_ns = kSecond) {
  Feed(decoder, sink, std::vector<uint8_t>(text.begin(), text.end()), port, now_ns);
}

// The one reason a sink saw, or kNone.
DropReason OnlyDrop(const RecordingSink& sink) {
  if (sink.total_drops() != 1) return DropReason::kNone;
  for (size_t r = 0; r < sink.drops.size(); ++r) {
    if (sink.drops[r] > 0) return static_cast<DropReason>(r);
  }
  return DropReason::kNone;
}

Quat Normalize(Quat q) { return FromGlm(glm::normalize(ToGlm(q))); }

// A pose that turns every bone differently.
std::vector<Quat> SomePose(float phase = 0.0f) {
  std::vector<Quat> pose(kAxisBones);
  for (size_t j = 0; j < pose.size(); ++j) {
    const float t = phase + 0.1f * static_cast<float>(j);
    pose[j] = Normalize(Quat{std::sin(t), 0.3f * std::cos(2 * t), -0.2f, 1.0f});
  }
  return pose;
}

struct Emulated {
  explicit Emulated(emulators::AxisOptions options = {}, std::string name = "Performer", uint32_t id = 3)
      : emulator(emulators::MakeAxisWith(AxisSkeleton(), emulators::Actor{std::move(name), id}, options).value()) {}
  // Every datagram of one frame.
  std::vector<std::vector<uint8_t>> Frame(uint64_t index, const std::vector<Quat>& rotations, Vec3 root) {
    out.Clear();
    emulator->Encode({rotations, root, index, index * 16'666'667}, out);
    std::vector<std::vector<uint8_t>> pieces;
    for (size_t i = 0; i < out.size(); ++i) pieces.emplace_back(out[i].begin(), out[i].end());
    return pieces;
  }
  // A frame that fits one datagram.
  std::vector<uint8_t> One(uint64_t index, const std::vector<Quat>& rotations = SomePose(), Vec3 root = Vec3(1, 95, -3)) {
    std::vector<std::vector<uint8_t>> pieces = Frame(index, rotations, root);
    EXPECT_EQ(pieces.size(), 1u);
    return pieces.at(0);
  }
  std::unique_ptr<emulators::Emulator> emulator;
  emulators::Datagrams out;
};

// A binary frame written here from the header tables, apart from the emulator.
struct Header {
  bool v11 = true;
  uint32_t index = 0;
  std::string name = "Avatar00";
  uint32_t frame = 0;
  bool displacement = false;
  bool reference = false;
};
std::vector<uint8_t> Binary(const Header& h, const std::vector<float>& values) {
  std::vector<uint8_t> b(64, 0);
  b[0] = 0xFF, b[1] = 0xDD, b[4] = 1, b[5] = 1;
  const uint16_t count = static_cast<uint16_t>(values.size());
  std::memcpy(&b[6], &count, 2);
  const size_t name_at = h.v11 ? 14 : 22;
  if (h.v11) {
    b[8] = h.displacement, b[9] = h.reference;
    std::memcpy(&b[10], &h.index, 4);
    std::memcpy(&b[46], &h.frame, 4);
  } else {
    const uint32_t displacement = h.displacement, reference = h.reference;
    std::memcpy(&b[10], &displacement, 4);
    std::memcpy(&b[14], &reference, 4);
    std::memcpy(&b[18], &h.index, 4);
  }
  std::memcpy(&b[name_at], h.name.data(), std::min<size_t>(h.name.size(), 32));
  b[62] = 0xFF, b[63] = 0xEE;
  const size_t at = b.size();
  b.resize(at + 4 * values.size());
  std::memcpy(b.data() + at, values.data(), 4 * values.size());
  return b;
}

// Without displacement: the Hips' position, then Y, X, Z degrees per bone, all zero but those given.
std::vector<float> Rotations(Vec3 hips, size_t bone = 0, std::array<float, 3> yxz = {0, 0, 0}) {
  std::vector<float> v(3 + 3 * kAxisBones, 0.0f);
  v[0] = hips.x, v[1] = hips.y, v[2] = hips.z;
  for (size_t i = 0; i < 3; ++i) v[3 + 3 * bone + i] = yxz[i];
  return v;
}

std::string Text(uint32_t index, const std::string& name, const std::vector<float>& values) {
  std::ostringstream s;
  s << index << ' ' << name;
  for (float v : values) s << ' ' << v;
  s << " ||\r\n";
  return s.str();
}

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

// Each kind of unusable datagram, fed after a good frame, is dropped with its reason and nothing else.
TEST(Axis, EachKindOfBadDatagramIsDroppedWithItsReason) {
  Emulated neuron;
  const std::vector<uint8_t> good = neuron.One(5);
  const auto drop = [&](std::vector<uint8_t> bytes) {
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, good);
    EXPECT_EQ(sink.poses.size(), 1u);
    Feed(decoder, sink, std::move(bytes));
    EXPECT_EQ(sink.poses.size(), 1u);
    EXPECT_EQ(sink.announcements.size(), 1u);
    EXPECT_EQ(sink.total_drops(), 1u);
    return OnlyDrop(sink);
  };
  const auto text = [&](const std::string& t) { return drop(std::vector<uint8_t>(t.begin(), t.end())); };
  const float nan = std::numeric_limits<float>::quiet_NaN();

  EXPECT_EQ(drop({}), DropReason::kEmpty);
  EXPECT_EQ(drop({0x00, 0x01, 0x02, 0x03}), DropReason::kAxisNotAxis);
  EXPECT_EQ(text("/VMC/Ext/Bone/Pos ||"), DropReason::kAxisNotAxis);
  // Binary headers: cut short, without the end token, with flags that are not BOOLs or disagree with the count.
  EXPECT_EQ(drop(std::vector<uint8_t>(good.begin(), good.begin() + 40)), DropReason::kAxisHeader);
  std::vector<uint8_t> token = good;
  token[63] = 0x00;
  EXPECT_EQ(drop(token), DropReason::kAxisHeader);
  std::vector<uint8_t> flags = good;
  flags[8] = 2;
  EXPECT_EQ(drop(flags), DropReason::kAxisHeader);
  Header h;
  h.displacement = false;
  std::vector<float> with_displacement(354, 0.0f);
  EXPECT_EQ(drop(Binary(h, with_displacement)), DropReason::kAxisHeader);  // v11 says none, DataCount says 354
  std::vector<uint8_t> version = good;
  version[5] = 2;
  EXPECT_EQ(drop(version), DropReason::kAxisVersion);
  // A count that fits no layout of 59 bones, in either form.
  EXPECT_EQ(drop(Binary(Header{}, std::vector<float>(200, 0.0f))), DropReason::kJointCountMismatch);
  EXPECT_EQ(text(Text(0, "Avatar00", std::vector<float>(179, 0.0f))), DropReason::kJointCountMismatch);
  EXPECT_EQ(text(Text(0, "Avatar00", std::vector<float>(400, 0.0f))), DropReason::kJointCountMismatch);
  // Longer than its header says.
  std::vector<uint8_t> longer = good;
  longer.insert(longer.end(), 4, 0);
  EXPECT_EQ(drop(longer), DropReason::kAxisLength);
  // Non-finite values.
  std::vector<float> values = Rotations(Vec3(0, 90, 0));
  values[40] = nan;
  EXPECT_EQ(drop(Binary(Header{}, values)), DropReason::kNonFinite);
  EXPECT_EQ(text("0 Avatar00 nan" + Text(0, "", std::vector<float>(179, 1.0f)).substr(2)), DropReason::kNonFinite);
  EXPECT_EQ(text("0 Avatar00 1e99" + Text(0, "", std::vector<float>(179, 1.0f)).substr(2)), DropReason::kNonFinite);
  // Malformed text: index, name or value.
  EXPECT_EQ(text("12abc Avatar00" + Text(0, "", std::vector<float>(180, 1.0f)).substr(2)), DropReason::kAxisText);
  EXPECT_EQ(text("0 ||"), DropReason::kAxisText);
  EXPECT_EQ(text("0 Avatar00 1.5 x2.0" + Text(0, "", std::vector<float>(178, 1.0f)).substr(2)), DropReason::kAxisText);
  EXPECT_EQ(text("0 " + std::string(33, 'A') + Text(0, "", std::vector<float>(180, 1.0f)).substr(2)), DropReason::kAxisText);
  {
    // After a terminator, what follows must begin a frame.
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, Text(0, "Avatar00", std::vector<float>(180, 1.0f)) + "garbage");
    EXPECT_EQ(sink.poses.size(), 1u);
    EXPECT_EQ(OnlyDrop(sink), DropReason::kAxisText);
  }

  axis::Decoder decoder;
  RecordingSink sink;
  std::vector<uint8_t> big = good;
  Datagram d{big, net::Endpoint::LoopbackV4(50000), 1, true, 0};
  decoder.Decode(d, sink);
  EXPECT_EQ(OnlyDrop(sink), DropReason::kTooLarge);
}

TEST(Axis, SplitFramesAreJoinedAndBoundedAndAnAbandonedOneIsCounted) {
  emulators::AxisOptions options;
  options.split_at = 1024;
  Emulated neuron(options);
  const std::vector<std::vector<uint8_t>> a = neuron.Frame(1, SomePose(), Vec3(0, 90, 0));
  const std::vector<std::vector<uint8_t>> b = neuron.Frame(2, SomePose(), Vec3(0, 90, 0));
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].size(), 1024u);
  EXPECT_EQ(a[1].size(), 1480u - 1024u);
  {
    // The next frame begins before the rest of the first came: the first is dropped, the second read.
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, a[0]);
    Feed(decoder, sink, b[0]);
    EXPECT_EQ(OnlyDrop(sink), DropReason::kAxisIncomplete);
    Feed(decoder, sink, b[1]);
    ASSERT_EQ(sink.poses.size(), 1u);
    EXPECT_EQ(sink.poses[0].sequence, 2u);
  }
  {
    // A continuation longer than the frame's rest.
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, a[0]);
    std::vector<uint8_t> rest = a[1];
    rest.push_back(0);
    Feed(decoder, sink, rest);
    EXPECT_EQ(OnlyDrop(sink), DropReason::kAxisLength);
    EXPECT_TRUE(sink.poses.empty());
  }
  {
    // Each socket joins its own frames: another port's datagram does not continue this one's.
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, a[0], 50000);
    Feed(decoder, sink, b[0], 50001);
    Feed(decoder, sink, a[1], 50000);
    Feed(decoder, sink, b[1], 50001);
    EXPECT_EQ(sink.total_drops(), 0u);
    EXPECT_EQ(sink.poses.size(), 2u);
  }
  {
    // Text split anywhere, even inside its terminator, and text that never ends is bounded.
    const std::string frame = Text(4, "Avatar04", Rotations(Vec3(0, 90, 0), 3, {10, 20, 30}));
    const size_t cut = frame.find("||") + 1;
    axis::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, frame.substr(0, cut));
    EXPECT_TRUE(sink.poses.empty());
    Feed(decoder, sink, frame.substr(cut));
    ASSERT_EQ(sink.poses.size(), 1u);
    EXPECT_EQ(sink.poses[0].stream, "axis:Avatar04");
    const std::array<double, 3> radians{10 * kDegreesToRadians, 20 * kDegreesToRadians, 30 * kDegreesToRadians};
    EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[3], FromGlm(QuatFromEuler(EulerOrder{{1, 0, 2}}, radians)), 1e-6));
    std::string endless = "0 Avatar00";
    while (endless.size() < axis::kMaxPendingBytes) endless += " 1.000000";
    Feed(decoder, sink, endless.substr(0, 9000));
    EXPECT_EQ(sink.total_drops(), 0u);
    Feed(decoder, sink, endless.substr(9000));
    EXPECT_EQ(OnlyDrop(sink), DropReason::kAxisLength);
  }
}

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
