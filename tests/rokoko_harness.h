// SPDX-License-Identifier: MIT
//
// What the Rokoko Studio decoder's tests (rokoko*_test.cc) share: feeding a decoder, poses of the built-in
// character, our emulated Studio, JSON v3 frames written by hand in Rokoko's T-pose, and LZ4 frames written
// by liblz4.
#pragma once

#include <lz4frame.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "emulators/rokoko.h"
#include "protocols/rokoko/decoder.h"
#include "recording_sink.h"
#include "rig/rokoko_skeleton.h"
#include "test_support.h"

namespace animera::rokoko_harness {

using test::RecordingSink;

constexpr double kPi = 3.14159265358979323846;

inline void Feed(rokoko::Decoder& decoder, IngressSink& sink, std::vector<uint8_t> bytes, uint64_t now_ns = 1'000'000,
          uint16_t port = 50000, bool truncated = false) {
  Datagram d{bytes, net::Endpoint::LoopbackV4(port), now_ns, truncated, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}
inline void Feed(rokoko::Decoder& decoder, IngressSink& sink, const std::string& text, uint64_t now_ns = 1'000'000, uint16_t port = 50000) {
  Feed(decoder, sink, std::vector<uint8_t>(text.begin(), text.end()), now_ns, port);
}

// The only reason `sink` counted, or kNone (and a failure) when it counted other than one drop.
inline DropReason OnlyDrop(const RecordingSink& sink) {
  EXPECT_EQ(sink.total_drops(), 1u);
  for (size_t r = 0; r < sink.drops.size(); ++r) {
    if (sink.drops[r] > 0) return static_cast<DropReason>(r);
  }
  return DropReason::kNone;
}

inline Quat Normalize(Quat q) { return FromGlm(glm::normalize(ToGlm(q))); }

// Local rotations that bend every joint a little, differently.
inline std::vector<Quat> Bent(float amount = 1.0f) {
  std::vector<Quat> rotations(kRokokoJoints);
  const Skeleton& s = RokokoSkeleton();
  for (size_t j = 0; j < rotations.size(); ++j) {
    const float f = amount * static_cast<float>(j + 1);
    const Quat bend = Normalize(Quat{0.03f * f, -0.02f * f, 0.05f, 1.0f});
    rotations[j] = s[j].rest_rotation * bend;
  }
  return rotations;
}

inline std::vector<Quat> Rest() {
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
inline emulators::RokokoScene Plain() {
  emulators::RokokoScene scene;
  scene.lz4 = false;
  return scene;
}

inline std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

inline std::vector<uint8_t> Lz4(std::string_view text, bool largest = false, int flags = 0);

// --- Frames written by hand -------------------------------------------------------------------------

// Studio's Smartsuit T-pose for the body, as Rokoko's table gives it (x, y, z, w).
struct TableRow {
  const char* joint;
  double x, y, z, w;
};
inline const TableRow kBodyTPose[] = {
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

inline glm::dquat Row(const TableRow& r) { return glm::normalize(glm::dquat(r.w, r.x, r.y, r.z)); }

inline std::string Joint(const std::string& name, const glm::dquat& q, glm::dvec3 at = glm::dvec3(0.0)) {
  char text[400];
  std::snprintf(text, sizeof text, "\"%s\":{\"position\":{\"x\":%.9g,\"y\":%.9g,\"z\":%.9g},\"rotation\":{\"x\":%.9g,\"y\":%.9g,\"z\":%.9g,\"w\":%.9g}}",
                name.c_str(), at.x, at.y, at.z, q.x, q.y, q.z, q.w);
  return text;
}

// One actor's JSON v3 frame, the body standing in the T-pose unless `world` says otherwise.
inline std::string HandBuilt(const std::string& name, double timestamp, const std::vector<std::pair<std::string, glm::dquat>>& world = {},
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

// A frame's text made longer than a datagram's by spaces before its last brace.
inline std::string Padded(const std::vector<uint8_t>& json, size_t spaces) {
  std::string text(json.begin(), json.end());
  text.insert(text.size() - 1, spaces, ' ');
  return text;
}

// An LZ4 frame of `text` written by liblz4; with `largest`, in 4 MiB linked blocks (the streaming
// functions keep the block size asked for, where LZ4F_compressFrame would shrink it to the text's);
// `flags`, FLG's bits: 0x20 independent blocks, 0x10 block checksums, 0x08 the content size, 0x04 the
// content checksum.
inline std::vector<uint8_t> Lz4(std::string_view text, bool largest, int flags) {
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

}  // namespace animera::rokoko_harness
