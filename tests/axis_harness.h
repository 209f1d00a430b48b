// SPDX-License-Identifier: MIT
//
// For the Axis Neuron tests (axis_*_test.cc): feeding a decoder, the one drop a sink saw, our emulator's
// frames, and binary and string frames written here from the header tables, apart from the emulator.
#pragma once

#include <array>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "emulators/axis.h"
#include "protocols/axis/decoder.h"
#include "recording_sink.h"
#include "rig/axis_skeleton.h"
#include "test_support.h"

namespace animera::axis_harness {

using test::RecordingSink;

inline constexpr uint64_t kSecond = 1'000'000'000ull;

inline void Feed(IngressDecoder& decoder, RecordingSink& sink, std::vector<uint8_t> bytes, uint16_t port = 50000,
                 uint64_t now_ns = kSecond, uint32_t host = 0) {
  net::Endpoint from = net::Endpoint::LoopbackV4(port);
  if (host != 0) from = net::Endpoint::Parse("10.0.0." + std::to_string(host), port).value();
  Datagram d{bytes, from, now_ns, false, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}

inline void Feed(IngressDecoder& decoder, RecordingSink& sink, const std::string& text, uint16_t port = 50000,
                 uint64_t now_ns = kSecond) {
  Feed(decoder, sink, std::vector<uint8_t>(text.begin(), text.end()), port, now_ns);
}

// The one reason a sink saw, or kNone.
inline DropReason OnlyDrop(const RecordingSink& sink) {
  if (sink.total_drops() != 1) return DropReason::kNone;
  for (size_t r = 0; r < sink.drops.size(); ++r) {
    if (sink.drops[r] > 0) return static_cast<DropReason>(r);
  }
  return DropReason::kNone;
}

inline Quat Normalize(Quat q) { return FromGlm(glm::normalize(ToGlm(q))); }

// A pose that turns every bone differently.
inline std::vector<Quat> SomePose(float phase = 0.0f) {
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
inline std::vector<uint8_t> Binary(const Header& h, const std::vector<float>& values) {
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
inline std::vector<float> Rotations(Vec3 hips, size_t bone = 0, std::array<float, 3> yxz = {0, 0, 0}) {
  std::vector<float> v(3 + 3 * kAxisBones, 0.0f);
  v[0] = hips.x, v[1] = hips.y, v[2] = hips.z;
  for (size_t i = 0; i < 3; ++i) v[3 + 3 * bone + i] = yxz[i];
  return v;
}

inline std::string Text(uint32_t index, const std::string& name, const std::vector<float>& values) {
  std::ostringstream s;
  s << index << ' ' << name;
  for (float v : values) s << ' ' << v;
  s << " ||\r\n";
  return s.str();
}

}  // namespace animera::axis_harness
