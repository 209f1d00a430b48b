// SPDX-License-Identifier: MIT
//
// What the NatNet decoder's tests (natnet*_test.cc) share: feeding a decoder, NatNet messages built by hand
// (NatNet 3.0, or 4.2 with byte sizes and rest rotations: a third writer, apart from the emulator and the
// decoder), and the emulator played frame by frame.
#pragma once

#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "emulators/natnet.h"
#include "protocols/natnet/decoder.h"
#include "protocols/natnet/messages.h"
#include "recording_sink.h"
#include "rig/natnet_skeleton.h"
#include "test_support.h"

namespace animera::natnet_harness {

using test::RecordingSink;

inline const net::Endpoint kMotive = net::Endpoint::Parse("10.0.0.9:1511").value();

inline void Feed(natnet::Decoder& decoder, RecordingSink& sink, std::vector<uint8_t> bytes, uint64_t now_ns = 1'000'000,
          net::Endpoint from = kMotive) {
  Datagram d{bytes, from, now_ns, false, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}

inline DropReason OnlyDrop(const RecordingSink& sink) {
  DropReason found = DropReason::kNone;
  for (size_t r = 0; r < sink.drops.size(); ++r) {
    if (sink.drops[r] > 0) found = static_cast<DropReason>(r);
  }
  EXPECT_EQ(sink.total_drops(), 1u);
  return found;
}

inline Quat Normalize(Quat q) { return FromGlm(glm::normalize(ToGlm(q))); }

// --- NatNet messages by hand: NatNet 3.0, or 4.2 (byte sizes, rest rotations) ------------------------

class Message {
 public:
  explicit Message(uint16_t id) { Put(id), Put<uint16_t>(0); }
  template <typename T>
  Message& Put(T v) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof v);
    return *this;
  }
  Message& Text(const std::string& s) {
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0);
    return *this;
  }
  Message& V3(Vec3 v) { return Put(v.x).Put(v.y).Put(v.z); }
  Message& Q(Quat q) { return Put(q.x).Put(q.y).Put(q.z).Put(q.w); }
  size_t size() const { return bytes_.size(); }
  void PatchI32(size_t at, int32_t v) { std::memcpy(bytes_.data() + at, &v, 4); }
  std::vector<uint8_t> Done() {
    const uint16_t n = static_cast<uint16_t>(bytes_.size() - 4);
    std::memcpy(bytes_.data() + 2, &n, 2);
    return bytes_;
  }

 private:
  std::vector<uint8_t> bytes_;
};

struct HandBone {
  std::string name;
  int32_t id, parent;
  Vec3 offset{0.0f};
  Quat rest = kIdentityQuat;
};
struct HandSkeleton {
  std::string name;
  int32_t id;
  std::vector<HandBone> bones;
};

// The built-in character as a hand-written description.
inline HandSkeleton Builtin(const std::string& name, int32_t id) {
  HandSkeleton s{name, id, {}};
  const Skeleton& k = NatNetSkeleton();
  for (size_t j = 0; j < k.size(); ++j) s.bones.push_back({k[j].name, static_cast<int32_t>(j + 1), k[j].parent + 1, k[j].offset});
  return s;
}

inline std::vector<uint8_t> Definitions(const std::vector<HandSkeleton>& skeletons, bool v42 = false,
                                 const std::vector<HandBone>& rigid_bodies = {}) {
  Message m(5);
  m.Put(static_cast<int32_t>(skeletons.size() + rigid_bodies.size()));
  const auto bone = [&](const HandBone& b) {
    m.Text(b.name).Put(b.id).Put(b.parent).V3(b.offset);
    if (v42) m.Q(b.rest);
    m.Put<int32_t>(0);  // markers
  };
  for (const HandBone& rb : rigid_bodies) {
    m.Put<int32_t>(1);
    const size_t at = m.size();
    if (v42) m.Put<int32_t>(0);
    bone(rb);
    if (v42) m.PatchI32(at, static_cast<int32_t>(m.size() - at - 4));
  }
  for (const HandSkeleton& s : skeletons) {
    m.Put<int32_t>(2);
    const size_t at = m.size();
    if (v42) m.Put<int32_t>(0);
    m.Text(s.name).Put(s.id).Put(static_cast<int32_t>(s.bones.size()));
    for (const HandBone& b : s.bones) bone(b);
    if (v42) m.PatchI32(at, static_cast<int32_t>(m.size() - at - 4));
  }
  return m.Done();
}

struct HandRecord {
  int32_t id;
  Vec3 position{0.0f};
  Quat rotation = kIdentityQuat;
  bool tracked = true;
};
struct HandPose {
  int32_t skeleton;
  std::vector<HandRecord> bones;
};

// A NatNet 3.0 frame.
inline std::vector<uint8_t> Frame(int32_t number, const std::vector<HandPose>& skeletons, const std::vector<HandRecord>& bodies = {},
                           uint16_t params = 0) {
  Message m(7);
  const auto record = [&](const HandRecord& r) { m.Put(r.id).V3(r.position).Q(r.rotation).Put(0.0f).Put<int16_t>(r.tracked ? 1 : 0); };
  m.Put(number).Put<int32_t>(0).Put<int32_t>(0);  // no marker sets, no legacy markers
  m.Put(static_cast<int32_t>(bodies.size()));
  for (const HandRecord& r : bodies) record(r);
  m.Put(static_cast<int32_t>(skeletons.size()));
  for (const HandPose& s : skeletons) {
    m.Put(s.skeleton).Put(static_cast<int32_t>(s.bones.size()));
    for (const HandRecord& r : s.bones) record(r);
  }
  m.Put<int32_t>(0).Put<int32_t>(0).Put<int32_t>(0);  // labeled markers, force plates, devices
  m.Put<uint32_t>(0).Put<uint32_t>(0).Put(1.5 + number / 120.0).Put<uint64_t>(1).Put<uint64_t>(2).Put<uint64_t>(3);
  m.Put(params).Put<int32_t>(0);
  return m.Done();
}

// The built-in skeleton posed: every bone in local coordinates, rotated about Y by its index.
inline HandPose Posed(int32_t skeleton, float angle = 0.1f) {
  HandPose p{skeleton, {}};
  const Skeleton& k = NatNetSkeleton();
  for (size_t j = 0; j < k.size(); ++j) {
    const float a = angle * static_cast<float>(j);
    p.bones.push_back({(skeleton << 16) | static_cast<int32_t>(j + 1), j == 0 ? Vec3(0.1f, 0.9f, -0.2f) : k[j].offset,
                       Quat{0.0f, std::sin(a / 2), 0.0f, std::cos(a / 2)}});
  }
  return p;
}

inline natnet::Decoder PassiveV3() {
  natnet::DecoderOptions options;
  options.version = natnet::Version{3, 0};
  return natnet::Decoder(options);
}

// --- The emulator ---------------------------------------------------------------------------------------

struct Played {
  emulators::NatNetOptions options;
  std::unique_ptr<emulators::Emulator> motive;
  emulators::Datagrams out;
  explicit Played(emulators::NatNetOptions o = {}, std::string name = "Performer", uint32_t id = 3)
      : options(o), motive(emulators::MakeNatNet(NatNetSkeleton(), {name, id}, o).value()) {}
  std::vector<uint8_t> Definitions() {
    out.Clear();
    motive->Describe(out);
    return {out[0].begin(), out[0].end()};
  }
  std::vector<uint8_t> Frame(uint64_t index, const std::vector<Quat>& rotations, Vec3 root) {
    out.Clear();
    motive->Encode({rotations, root, index, index * 8'333'333}, out);
    return {out[0].begin(), out[0].end()};
  }
  std::vector<uint8_t> Answer(std::vector<uint8_t> request) {
    out.Clear();
    motive->Answer(request, out);
    return out.size() == 0 ? std::vector<uint8_t>{} : std::vector<uint8_t>(out[0].begin(), out[0].end());
  }
};

inline std::vector<Quat> SomePose(float phase) {
  std::vector<Quat> r(kNatNetBones);
  for (size_t j = 0; j < r.size(); ++j) {
    const float f = static_cast<float>(j) + phase;
    r[j] = Normalize(Quat{0.3f * std::sin(f), 0.2f * std::cos(1.3f * f), 0.1f * std::sin(0.7f * f), 1.0f});
  }
  return r;
}

}  // namespace animera::natnet_harness
