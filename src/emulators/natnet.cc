// SPDX-License-Identifier: MIT
//
// Motive's NatNet stream (docs/suits.md, "OptiTrack NatNet"), written from the wire notes: little-endian
// messages of a u16 id, a u16 payload size and the payload. What each version adds:
//   model definitions: an i32 byte size per dataset (4.1+); per bone a name (2.0+), a rest rotation
//     (4.2+), a marker count (3.0+: none here);
//   frames: an i32 byte count after every section's count (4.1+); skeletons (2.1+), assets (4.1+),
//     labeled markers (2.3+), force plates (2.9+), devices (2.11+), all empty here but the skeleton; per
//     bone record a marker count (before 3.0: none here), a mean error (2.0+), tracking params (2.6+);
//     the suffix's software latency (before 3.0), f64 timestamp (2.7+, f32 before), camera and transmit
//     ticks (3.0+), precision time stamps (4.1+).
// Bone ids are 1-based in skeleton order; in frames a bone's id carries the skeleton's in its high 16
// bits. Global coordinates: each bone's world rotation and position; local: the local rotation, and
// the offset as position (the root's own position in both).
#include "emulators/natnet.h"

#include <array>
#include <cstring>
#include <string>
#include <vector>

namespace animera::emulators {
namespace {

constexpr uint16_t kConnect = 0, kServerInfo = 1, kRequestModelDef = 4, kModelDef = 5, kFrameOfData = 7, kKeepAlive = 10,
                   kUnrecognized = 100;
constexpr uint64_t kClockHz = 10'000'000;  // Motive's high-resolution clock, ticks per second

class Bytes {
 public:
  explicit Bytes(std::vector<uint8_t>& out) : out_(out) {}
  template <typename T>
  void Put(T value) {
    const auto* b = reinterpret_cast<const uint8_t*>(&value);  // little-endian hosts only, as the build requires
    out_.insert(out_.end(), b, b + sizeof value);
  }
  void Text(std::string_view s) {
    out_.insert(out_.end(), s.begin(), s.end());
    out_.push_back(0);
  }
  void Vector(Vec3 v) { Put(v.x), Put(v.y), Put(v.z); }
  void Rotation(Quat q) { Put(q.x), Put(q.y), Put(q.z), Put(q.w); }
  size_t size() const { return out_.size(); }
  // A u32 or u16 written later at `at` (sizes known once what they measure is in).
  template <typename T>
  void PutAt(size_t at, T value) {
    std::memcpy(out_.data() + at, &value, sizeof value);
  }

 private:
  std::vector<uint8_t>& out_;
};

class Motive final : public Emulator {
 public:
  Motive(const Skeleton& skeleton, const Actor& actor, const NatNetOptions& options)
      : skeleton_(skeleton), actor_(actor), options_(options), world_(skeleton.size()), position_(skeleton.size()) {}

  void Describe(Datagrams& out) override { Definitions(out.Add()); }

  void Encode(const Frame& frame, Datagrams& out) override {
    std::vector<uint8_t>& buffer = out.Add();
    Bytes b(buffer);
    const size_t header = Header(b, kFrameOfData);
    b.Put(static_cast<int32_t>(frame.index));
    EmptySection(b);  // marker sets
    EmptySection(b);  // legacy unlabeled markers
    EmptySection(b);  // rigid bodies
    if (AtLeast(2, 1)) {
      b.Put<int32_t>(1);
      const size_t bytes = SectionSize(b);
      b.Put(static_cast<int32_t>(actor_.id));
      b.Put(static_cast<int32_t>(skeleton_.size()));
      Pose(frame);
      for (size_t j = 0; j < skeleton_.size(); ++j) {
        b.Put(static_cast<int32_t>((actor_.id << 16) | static_cast<uint32_t>(j + 1)));
        b.Vector(options_.local ? (j == 0 ? frame.root_position : skeleton_[j].offset) : Vec3(position_[j]));
        b.Rotation(options_.local ? frame.rotations[j] : FromGlm(world_[j]));
        if (!AtLeast(3, 0)) b.Put<int32_t>(0);  // no markers
        if (AtLeast(2, 0)) b.Put<float>(0.0f);  // mean marker error
        if (AtLeast(2, 6)) b.Put<int16_t>(0x01);  // tracked
      }
      EndSection(b, bytes);
    }
    if (AtLeast(4, 1)) EmptySection(b);  // assets
    if (AtLeast(2, 3)) EmptySection(b);  // labeled markers
    if (AtLeast(2, 9)) EmptySection(b);  // force plates
    if (AtLeast(2, 11)) EmptySection(b);  // devices
    const double seconds = static_cast<double>(frame.time_ns) * 1e-9;
    if (!AtLeast(3, 0)) b.Put<float>(0.0f);  // software latency
    b.Put<uint32_t>(0);  // timecode
    b.Put<uint32_t>(0);  // subframe
    if (AtLeast(2, 7)) {
      b.Put(seconds);
    } else {
      b.Put(static_cast<float>(seconds));
    }
    if (AtLeast(3, 0)) {
      const uint64_t ticks = frame.time_ns / (1'000'000'000 / kClockHz);
      b.Put(ticks);  // camera mid-exposure
      b.Put(ticks);  // camera data received
      b.Put(ticks);  // transmit
    }
    if (AtLeast(4, 1)) {
      b.Put<uint32_t>(0);  // precision time stamp: none
      b.Put<uint32_t>(0);
    }
    b.Put<int16_t>(0);  // frame params
    b.Put<int32_t>(0);  // end of data
    EndMessage(b, header);
  }

  void Answer(std::span<const uint8_t> request, Datagrams& replies) override {
    if (request.size() < 4) return;
    uint16_t id = 0;
    std::memcpy(&id, request.data(), 2);
    if (id == kConnect) return ServerInfo(replies.Add());
    if (id == kRequestModelDef) return Definitions(replies.Add());
    if (id == kKeepAlive) return;
    Bytes b(replies.Add());
    EndMessage(b, Header(b, kUnrecognized));
  }

 private:
  bool AtLeast(uint8_t major, uint8_t minor) const {
    return options_.major > major || (options_.major == major && options_.minor >= minor);
  }
  static size_t Header(Bytes& b, uint16_t id) {
    const size_t at = b.size();
    b.Put(id);
    b.Put<uint16_t>(0);
    return at;
  }
  static void EndMessage(Bytes& b, size_t header) { b.PutAt(header + 2, static_cast<uint16_t>(b.size() - header - 4)); }
  // 4.1+: a byte count after a section's count, written once its items are in.
  size_t SectionSize(Bytes& b) const {
    const size_t at = b.size();
    if (AtLeast(4, 1)) b.Put<int32_t>(0);
    return at;
  }
  void EndSection(Bytes& b, size_t at) const {
    if (AtLeast(4, 1)) b.PutAt(at, static_cast<int32_t>(b.size() - at - 4));
  }
  void EmptySection(Bytes& b) const {
    b.Put<int32_t>(0);
    EndSection(b, SectionSize(b));
  }

  void ServerInfo(std::vector<uint8_t>& buffer) const {
    Bytes b(buffer);
    const size_t header = Header(b, kServerInfo);
    char name[256] = "Motive";
    for (char c : name) b.Put(c);
    for (const uint8_t v : std::array<uint8_t, 4>{3, 1, 0, 0}) b.Put(v);  // Motive's version
    for (const uint8_t v : std::array<uint8_t, 4>{options_.major, options_.minor, 0, 0}) b.Put(v);
    if (AtLeast(3, 0)) {
      b.Put(kClockHz);
      b.Put(kNatNetDataPort);
      b.Put<uint8_t>(0);  // unicast
      for (const uint8_t v : std::array<uint8_t, 4>{239, 255, 42, 99}) b.Put(v);
    }
    EndMessage(b, header);
  }

  void Definitions(std::vector<uint8_t>& buffer) const {
    Bytes b(buffer);
    const size_t header = Header(b, kModelDef);
    b.Put<int32_t>(1);  // one dataset
    b.Put<int32_t>(2);  // a skeleton
    const size_t size = SectionSize(b);  // the same i32 byte size, per dataset here
    b.Text(actor_.name);
    b.Put(static_cast<int32_t>(actor_.id));
    b.Put(static_cast<int32_t>(skeleton_.size()));
    for (size_t j = 0; j < skeleton_.size(); ++j) {
      const Joint& joint = skeleton_[j];
      if (AtLeast(2, 0)) b.Text(joint.name);
      b.Put(static_cast<int32_t>(j + 1));
      b.Put(static_cast<int32_t>(joint.parent + 1));  // the root's parent is 0, no bone
      b.Vector(joint.offset);
      if (AtLeast(4, 2)) b.Rotation(joint.rest_rotation);
      if (AtLeast(3, 0)) b.Put<int32_t>(0);  // no markers
    }
    EndSection(b, size);
    EndMessage(b, header);
  }

  // World rotations and positions from the locals, in double, parents first.
  void Pose(const Frame& frame) {
    for (size_t j = 0; j < skeleton_.size(); ++j) {
      const glm::dquat local = ToGlmD(frame.rotations[j]);
      const int p = skeleton_[j].parent;
      if (p < 0) {
        world_[j] = local;
        position_[j] = glm::dvec3(frame.root_position);
      } else {
        world_[j] = world_[static_cast<size_t>(p)] * local;
        position_[j] = position_[static_cast<size_t>(p)] + world_[static_cast<size_t>(p)] * glm::dvec3(skeleton_[j].offset);
      }
    }
  }

  const Skeleton skeleton_;
  const Actor actor_;
  const NatNetOptions options_;
  std::vector<glm::dquat> world_;
  std::vector<glm::dvec3> position_;
};

}  // namespace

Result<std::unique_ptr<Emulator>> MakeNatNet(const Skeleton& skeleton, const Actor& actor) { return MakeNatNet(skeleton, actor, {}); }

Result<std::unique_ptr<Emulator>> MakeNatNet(const Skeleton& skeleton, const Actor& actor, const NatNetOptions& options) {
  const bool known = options.major >= 2 && (options.major < 4 || (options.major == 4 && options.minor <= 2));
  if (!known) return MakeError("natnet: NatNet " + std::to_string(options.major) + "." + std::to_string(options.minor) + " is not one we stream");
  if (actor.id > 0x7FFF) return MakeError("natnet: a skeleton id above 32767 does not fit a bone's id");
  // A frame's bone records and the definitions' bones must fit a message's u16 payload size.
  size_t names = actor.name.size() + 64;
  for (const Joint& j : skeleton.joints()) names += j.name.size() + 1 + 48;
  if (skeleton.size() * 40 + 128 > 0xFFFF || names > 0xFFFF) {
    return MakeError("natnet: " + skeleton.name() + " has too many bones for one NatNet message");
  }
  return std::unique_ptr<Emulator>(std::make_unique<Motive>(skeleton, actor, options));
}

}  // namespace animera::emulators
