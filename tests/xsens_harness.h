// SPDX-License-Identifier: MIT
//
// What the Xsens MVN decoder's tests (xsens*_test.cc) share: datagrams written by hand as the specification
// lays them out (big-endian), our emulator's, and feeding them to a decoder.
#pragma once

#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "emulators/xsens.h"
#include "protocols/xsens/decoder.h"
#include "recording_sink.h"
#include "rig/xsens_skeleton.h"
#include "test_support.h"

namespace animera::xsens_harness {

using test::RecordingSink;
using Bytes = std::vector<uint8_t>;

// Big-endian bytes written by hand, as the specification lays them out.
struct Writer {
  Bytes b;
  void U8(uint8_t v) { b.push_back(v); }
  void U16(uint16_t v) { U8(static_cast<uint8_t>(v >> 8)), U8(static_cast<uint8_t>(v)); }
  void U32(uint32_t v) { U16(static_cast<uint16_t>(v >> 16)), U16(static_cast<uint16_t>(v)); }
  void F32(float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    U32(u);
  }
  void Text(std::string_view s) {
    U32(static_cast<uint32_t>(s.size()));
    b.insert(b.end(), s.begin(), s.end());
  }
  // A pose item: id, position, quaternion given as w, x, y, z.
  void Item(int32_t id, Vec3 p, float w, float x, float y, float z) {
    U32(static_cast<uint32_t>(id));
    F32(p.x), F32(p.y), F32(p.z), F32(w), F32(x), F32(y), F32(z);
  }
};

struct HeaderFields {
  std::string type = "02";
  uint32_t sample = 1;
  uint8_t counter = 0x80;
  uint8_t items = 0;
  uint32_t time_ms = 0;
  uint8_t character = 0;
  uint8_t body = 23, props = 0, fingers = 0;
};

inline Bytes Mxtp(const HeaderFields& h, const Bytes& payload) {
  Writer w;
  for (char c : std::string("MXTP") + h.type) w.U8(static_cast<uint8_t>(c));
  w.U32(h.sample);
  w.U8(h.counter);
  w.U8(h.items);
  w.U32(h.time_ms);
  w.U8(h.character);
  w.U8(h.body), w.U8(h.props), w.U8(h.fingers);
  w.U16(0);
  w.U16(static_cast<uint16_t>(payload.size()));
  w.b.insert(w.b.end(), payload.begin(), payload.end());
  return w.b;
}


inline void Feed(xsens::Decoder& decoder, RecordingSink& sink, Bytes bytes, uint16_t port = 50000, uint64_t now_ns = 1'000'000,
          uint32_t host = 0) {
  net::Endpoint from = net::Endpoint::LoopbackV4(port);
  if (host != 0) from = net::Endpoint::Parse("10.0.0." + std::to_string(host), port).value();
  Datagram d{bytes, from, now_ns, false, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}

// The one reason a fresh decoder drops `bytes` for (after `before`), with nothing else reported.
inline DropReason OnlyDrop(const std::vector<Bytes>& before, Bytes bytes, xsens::DecoderOptions options = {}) {
  xsens::Decoder decoder(options);
  RecordingSink sink;
  for (const Bytes& b : before) Feed(decoder, sink, b);
  const size_t poses = sink.poses.size(), announced = sink.announcements.size();
  const uint64_t drops = sink.total_drops();
  Feed(decoder, sink, std::move(bytes));
  EXPECT_EQ(sink.poses.size(), poses);
  EXPECT_EQ(sink.announcements.size(), announced);
  EXPECT_EQ(sink.total_drops(), drops + 1);
  for (size_t r = 0; r < sink.drops.size(); ++r) {
    if (sink.drops[r] > 0) return static_cast<DropReason>(r);
  }
  return DropReason::kNone;
}

inline Quat Normalize(Quat q) { return FromGlm(glm::normalize(ToGlm(q))); }

inline std::vector<Quat> SomeRotations(size_t n) {
  std::vector<Quat> r(n);
  for (size_t j = 0; j < n; ++j) {
    const float f = static_cast<float>(j);
    r[j] = Normalize(Quat{0.3f * std::sin(f), 0.2f * std::cos(2 * f), -0.1f + 0.01f * f, 1.0f});
  }
  return r;
}

struct Emulated {
  explicit Emulated(const Skeleton& skeleton = XsensSkeleton(), emulators::XsensStreamOptions options = {}, uint32_t id = 0,
                    std::string name = "Performer")
      : emulator(emulators::MakeXsensWith(skeleton, emulators::Actor{std::move(name), id}, options).value()) {}
  std::vector<Bytes> Describe() {
    out.Clear();
    emulator->Describe(out);
    return All();
  }
  std::vector<Bytes> Frame(uint64_t index, const std::vector<Quat>& rotations, Vec3 root, uint64_t time_ns = 0) {
    out.Clear();
    emulator->Encode({rotations, root, index, time_ns == 0 ? index * 16'666'667 : time_ns}, out);
    return All();
  }
  Bytes Whole(uint64_t index, const std::vector<Quat>& rotations, Vec3 root = Vec3(0.0f, 0.0f, 0.932f)) {
    std::vector<Bytes> all = Frame(index, rotations, root);
    EXPECT_EQ(all.size(), 1u);
    return all.at(0);
  }
  std::vector<Bytes> All() const {
    std::vector<Bytes> v;
    for (size_t i = 0; i < out.size(); ++i) v.emplace_back(out[i].begin(), out[i].end());
    return v;
  }
  std::unique_ptr<emulators::Emulator> emulator;
  emulators::Datagrams out;
};

inline void FeedAll(xsens::Decoder& decoder, RecordingSink& sink, const std::vector<Bytes>& all, uint16_t port = 50000,
             uint64_t now_ns = 1'000'000, uint32_t host = 0) {
  for (const Bytes& b : all) Feed(decoder, sink, b, port, now_ns, host);
}

}  // namespace animera::xsens_harness
