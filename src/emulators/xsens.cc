// SPDX-License-Identifier: MIT
//
// MVN's stream (docs/suits.md, "Xsens MVN"), written from the protocol specification: every datagram
// a 24-byte header ("MXTP" and the type in two hex digits, the sample counter, the datagram counter
// with bit 7 on a sample's last datagram, the item count, the time code in milliseconds, the
// character id, the counts of body, prop and finger segments, two reserved bytes, the payload size),
// then its payload, all big-endian; strings an i32 length and the bytes. Segment ids are the body's
// index + 1, then (no props) the left hand's and the right hand's finger segments from 24.
#include "emulators/xsens.h"

#include <algorithm>
#include <cstring>
#include <utility>

#include "math/axes.h"
#include "rig/xsens_skeleton.h"

namespace animera::emulators {
namespace {

constexpr size_t kBody = 23;
constexpr size_t kWithFingers = 63;

// The Unity3D datagram's segment order (the specification's Table 3), by name.
constexpr std::string_view kUnityOrder[kBody] = {
    "Pelvis",       "RightUpperLeg", "RightLowerLeg", "RightFoot",   "RightToe",      "LeftUpperLeg",
    "LeftLowerLeg", "LeftFoot",      "LeftToe",       "L5",          "L3",            "T12",
    "T8",           "LeftShoulder",  "LeftUpperArm",  "LeftForeArm", "LeftHand",      "RightShoulder",
    "RightUpperArm", "RightForeArm", "RightHand",     "Neck",        "Head"};

// The T-pose points that mark the tips, as MVN names them.
struct TipPoint {
  std::string_view segment, point;
};
constexpr TipPoint kTips[] = {{"Head", "pTopOfHead"},       {"RightHand", "pRightTopOfHand"}, {"LeftHand", "pLeftTopOfHand"},
                              {"RightToe", "pRightToe"},    {"LeftToe", "pLeftToe"}};

class Writer {
 public:
  explicit Writer(std::vector<uint8_t>& out) : out_(out) {}
  void U8(uint8_t v) { out_.push_back(v); }
  void U16(uint16_t v) { Big(v, 2); }
  void U32(uint32_t v) { Big(v, 4); }
  void I32(int32_t v) { Big(static_cast<uint32_t>(v), 4); }
  void F32(float f) {
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    Big(bits, 4);
  }
  void Vector(Vec3 v) { F32(v.x), F32(v.y), F32(v.z); }
  void Rotation(Quat q) { F32(q.w), F32(q.x), F32(q.y), F32(q.z); }  // w first on this wire
  void Text(std::string_view s) {
    I32(static_cast<int32_t>(s.size()));
    out_.insert(out_.end(), s.begin(), s.end());
  }
  // The header, its payload size written by Finish once the payload is in.
  void Header(const char type[3], uint32_t sample, uint8_t counter, uint8_t items, uint32_t time_ms, uint8_t character,
              uint8_t fingers) {
    out_.insert(out_.end(), {'M', 'X', 'T', 'P', static_cast<uint8_t>(type[0]), static_cast<uint8_t>(type[1])});
    U32(sample);
    U8(counter);
    U8(items);
    U32(time_ms);
    U8(character);
    U8(static_cast<uint8_t>(kBody));
    U8(0);  // props
    U8(fingers);
    U16(0);  // reserved
    U16(0);  // the payload size
  }
  void Finish() {
    const size_t payload = out_.size() - 24;
    out_[22] = static_cast<uint8_t>(payload >> 8);
    out_[23] = static_cast<uint8_t>(payload);
  }

 private:
  void Big(uint32_t v, int bytes) {
    for (int i = bytes - 1; i >= 0; --i) out_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  std::vector<uint8_t>& out_;
};

class Xsens final : public Emulator {
 public:
  Xsens(const Skeleton& skeleton, const Actor& actor, const XsensStreamOptions& options)
      : skeleton_(skeleton), actor_(actor), options_(options), world_(skeleton.size()), position_(skeleton.size()) {
    fingers_ = skeleton.size() == kWithFingers ? 40 : 0;
    unit_ = options.centimetres ? 100.0f : 1.0f;
    AxisConvention mvn = kXsensAxes, unity = kUnityAxes;
    mvn.units_per_meter = unity.units_per_meter = unit_;
    to_unity_ = AxisChange::Between(mvn, unity);
    for (std::string_view name : kUnityOrder) unity_joints_.push_back(skeleton.Find(name));
  }

  void Describe(Datagrams& out) override {
    {
      Writer w(out.Add());
      w.Header("12", 0, 0x80, 1, 0, Id(), fingers_);
      w.Text("name:" + actor_.name + "\ncolor:EF7F1A\n");
      w.Finish();
    }
    {
      // The segments' origins, every segment at identity: each the sum of the offsets down to it.
      std::vector<Vec3> origin(skeleton_.size());
      Writer w(out.Add());
      w.Header("13", 0, 0x80, static_cast<uint8_t>(skeleton_.size()), 0, Id(), fingers_);
      w.I32(static_cast<int32_t>(skeleton_.size()));
      for (size_t j = 0; j < skeleton_.size(); ++j) {
        const int parent = skeleton_[j].parent;
        origin[j] = (parent < 0 ? Vec3(0.0f) : origin[static_cast<size_t>(parent)]) + skeleton_[j].offset;
        w.Text(skeleton_[j].name);
        w.Vector(origin[j] * unit_);
      }
      w.I32(0);
      w.Finish();
    }
    {
      Writer w(out.Add());
      std::vector<std::pair<size_t, TipPoint>> tips;
      for (const TipPoint& t : kTips) {
        const int j = skeleton_.Find(t.segment);
        if (j >= 0 && skeleton_[static_cast<size_t>(j)].end_site) tips.emplace_back(static_cast<size_t>(j), t);
      }
      w.Header("13", 0, 0x80, static_cast<uint8_t>(tips.size()), 0, Id(), fingers_);
      w.I32(0);
      w.I32(static_cast<int32_t>(tips.size()));
      uint16_t point = 0;
      for (const auto& [j, t] : tips) {
        w.U16(static_cast<uint16_t>(j + 1));
        w.U16(++point);
        w.Text(t.point);
        w.U32(0);  // flags
        w.Vector(*skeleton_[j].end_site * unit_);
      }
      w.Finish();
    }
  }

  void Encode(const Frame& frame, Datagrams& out) override {
    for (size_t j = 0; j < skeleton_.size(); ++j) {
      const int parent = skeleton_[j].parent;
      if (parent < 0) {
        world_[j] = frame.rotations[j];
        position_[j] = frame.root_position * unit_;
      } else {
        const size_t p = static_cast<size_t>(parent);
        world_[j] = world_[p] * frame.rotations[j];
        position_[j] = position_[p] + Rotate(world_[p], skeleton_[j].offset * unit_);
      }
    }
    const size_t items = options_.unity ? kBody : skeleton_.size();
    const size_t per = options_.segments_per_datagram == 0 ? items : options_.segments_per_datagram;
    const uint32_t sample = static_cast<uint32_t>(frame.index);
    const uint32_t time_ms = static_cast<uint32_t>(frame.time_ns / 1'000'000);
    for (size_t first = 0, part = 0; first < items; first += per, ++part) {
      const size_t n = std::min(per, items - first);
      const bool last = first + n == items;
      Writer w(out.Add());
      w.Header(options_.unity ? "05" : "02", sample, static_cast<uint8_t>(part | (last ? 0x80 : 0)), static_cast<uint8_t>(n), time_ms,
               Id(), fingers_);
      for (size_t i = first; i < first + n; ++i) {
        if (options_.unity) {
          // The Pelvis global, every other segment local to its parent, with its offset: in Unity's axes.
          const size_t j = static_cast<size_t>(unity_joints_[i]);
          w.I32(static_cast<int32_t>(i + 1));
          w.Vector(to_unity_.Position(j == 0 ? position_[0] : skeleton_[j].offset * unit_));
          w.Rotation(to_unity_.Rotation(frame.rotations[j]));
        } else {
          w.I32(static_cast<int32_t>(i + 1));
          w.Vector(position_[i]);
          w.Rotation(world_[i]);
        }
      }
      w.Finish();
    }
  }

 private:
  uint8_t Id() const { return static_cast<uint8_t>(actor_.id); }

  const Skeleton skeleton_;
  const Actor actor_;
  const XsensStreamOptions options_;
  uint8_t fingers_ = 0;
  float unit_ = 1.0f;
  AxisChange to_unity_;
  std::vector<int> unity_joints_;
  std::vector<Quat> world_;
  std::vector<Vec3> position_;
};

}  // namespace

Result<std::unique_ptr<Emulator>> MakeXsensWith(const Skeleton& skeleton, const Actor& actor, const XsensStreamOptions& options) {
  const std::string where = "xsens: " + skeleton.name();
  const Skeleton& mvn = XsensSkeletonWithFingers();
  if (skeleton.size() != kBody && skeleton.size() != kWithFingers) {
    return MakeError(where + " has " + std::to_string(skeleton.size()) + " joints; MVN streams 23 segments, or 63 with fingers");
  }
  if (options.unity && skeleton.size() != kBody) return MakeError(where + ": Unity3D poses carry no fingers");
  for (size_t j = 0; j < skeleton.size(); ++j) {
    if (skeleton[j].name != mvn[j].name || skeleton[j].parent != mvn[j].parent) {
      return MakeError(where + ": joint " + std::to_string(j) + " '" + skeleton[j].name + "' is not MVN's segment '" + mvn[j].name + "'");
    }
    if (AngleBetween(skeleton[j].rest_rotation, kIdentityQuat) > 1e-6) {
      return MakeError(where + ": joint '" + skeleton[j].name + "' has a rest rotation; MVN's T-pose has every segment at identity");
    }
  }
  if (actor.id > 255) return MakeError(where + ": MVN numbers characters 0 to 255, not " + std::to_string(actor.id));
  return std::unique_ptr<Emulator>(std::make_unique<Xsens>(skeleton, actor, options));
}

Result<std::unique_ptr<Emulator>> MakeXsens(const Skeleton& skeleton, const Actor& actor) {
  return MakeXsensWith(skeleton, actor, {});
}

}  // namespace animera::emulators
