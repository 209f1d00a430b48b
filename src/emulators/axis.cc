// SPDX-License-Identifier: MIT
//
// The bytes, from the Axis Neuron notes (docs/suits.md): a frame is DataCount little-endian floats;
// per bone, in the skeleton's order, its X, Y, Z position in centimetres when displacement is on (only
// the Hips' otherwise, once, first), then its rotation as BVH's "Yrotation Xrotation Zrotation"
// channels in degrees, R = Ry * Rx * Rz; a reference bone's six come before all of them. The binary
// header starts FF DD and the data version 00 00 01 01, and ends FF EE at 62; the string form is the
// avatar index, its name and the floats, separated by spaces and ended by "||".
#include "emulators/axis.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cstring>

#include "math/euler.h"

namespace animera::emulators {
namespace {

constexpr size_t kBones = 59;
constexpr double kDegreesPerRadian = 180.0 / 3.14159265358979323846;

class Axis final : public Emulator {
 public:
  Axis(const Skeleton& skeleton, const Actor& actor, const AxisOptions& options)
      : skeleton_(skeleton), actor_(actor), options_(options) {
    values_.reserve(6 + 6 * kBones);
  }

  void Describe(Datagrams&) override {}

  void Encode(const Frame& frame, Datagrams& out) override {
    values_.clear();
    if (options_.reference) values_.insert(values_.end(), 6, 0.0f);
    for (size_t j = 0; j < kBones; ++j) {
      const Vec3 position = j == 0 ? frame.root_position : skeleton_[j].offset;
      if (options_.displacement || j == 0) values_.insert(values_.end(), {position.x, position.y, position.z});
      // BVH's Y, X, Z channels: the angles of R = Ry Rx Rz.
      const std::array<double, 3> yxz = EulerFromQuat(EulerOrder{{1, 0, 2}}, ToGlmD(frame.rotations[j]));
      for (double radians : yxz) values_.push_back(static_cast<float>(radians * kDegreesPerRadian));
    }
    std::vector<uint8_t>& bytes = whole_;
    bytes.clear();
    if (options_.form == AxisOptions::Form::kBinary) {
      Header(static_cast<uint32_t>(frame.index), bytes);
      const size_t at = bytes.size();
      bytes.resize(at + 4 * values_.size());
      std::memcpy(bytes.data() + at, values_.data(), 4 * values_.size());
    } else {
      Text(bytes);
    }
    const size_t piece = options_.split_at == 0 ? bytes.size() : options_.split_at;
    for (size_t at = 0; at < bytes.size(); at += piece) {
      std::vector<uint8_t>& d = out.Add();
      d.insert(d.end(), bytes.begin() + static_cast<std::ptrdiff_t>(at),
               bytes.begin() + static_cast<std::ptrdiff_t>(std::min(bytes.size(), at + piece)));
    }
  }

 private:
  template <typename T>
  static void Put(std::vector<uint8_t>& b, T v) {
    const size_t at = b.size();
    b.resize(at + sizeof v);
    std::memcpy(b.data() + at, &v, sizeof v);  // little-endian hosts only, as the build requires
  }

  void Header(uint32_t frame_index, std::vector<uint8_t>& b) const {
    const uint8_t start[6] = {0xFF, 0xDD, 0x00, 0x00, 0x01, 0x01};  // token, then version 1.1.0.0 from build up
    b.insert(b.end(), start, start + 6);
    char name[32] = {};
    std::memcpy(name, actor_.name.data(), actor_.name.size());
    if (options_.header == AxisOptions::Header::kV11) {
      Put(b, static_cast<uint16_t>(values_.size()));
      Put(b, static_cast<uint8_t>(options_.displacement));
      Put(b, static_cast<uint8_t>(options_.reference));
      Put(b, actor_.id);
      b.insert(b.end(), name, name + 32);
      Put(b, frame_index);
      b.insert(b.end(), 12, 0);
    } else {
      Put(b, static_cast<uint32_t>(values_.size()));
      Put(b, static_cast<uint32_t>(options_.displacement));
      Put(b, static_cast<uint32_t>(options_.reference));
      Put(b, actor_.id);
      b.insert(b.end(), name, name + 32);
      b.insert(b.end(), 8, 0);
    }
    b.insert(b.end(), {0xFF, 0xEE});
  }

  void Text(std::vector<uint8_t>& b) const {
    char text[64];
    const auto put = [&b](const char* from, const char* to) { b.insert(b.end(), from, to); };
    put(text, std::to_chars(text, text + sizeof text, actor_.id).ptr);
    b.push_back(' ');
    put(actor_.name.data(), actor_.name.data() + actor_.name.size());
    for (float v : values_) {
      b.push_back(' ');
      put(text, std::to_chars(text, text + sizeof text, v, std::chars_format::fixed, 6).ptr);
    }
    const char end[] = " ||\r\n";
    put(end, end + 5);
  }

  const Skeleton skeleton_;
  const Actor actor_;
  const AxisOptions options_;
  std::vector<float> values_;
  std::vector<uint8_t> whole_;
};

}  // namespace

Result<std::unique_ptr<Emulator>> MakeAxisWith(const Skeleton& skeleton, const Actor& actor, const AxisOptions& options) {
  if (skeleton.size() != kBones) {
    return MakeError("axis: " + skeleton.name() + " has " + std::to_string(skeleton.size()) +
                     " joints; Axis Neuron broadcasts " + std::to_string(kBones) + " bones");
  }
  if (actor.name.size() > 31) return MakeError("axis: the avatar name '" + actor.name + "' is longer than 31 bytes");
  if (options.form == AxisOptions::Form::kText && (actor.name.empty() || actor.name.find_first_of(" \t\r\n|") != std::string::npos)) {
    return MakeError("axis: the string form cannot carry the avatar name '" + actor.name + "'");
  }
  return std::unique_ptr<Emulator>(std::make_unique<Axis>(skeleton, actor, options));
}

Result<std::unique_ptr<Emulator>> MakeAxis(const Skeleton& skeleton, const Actor& actor) {
  return MakeAxisWith(skeleton, actor, AxisOptions{});
}

}  // namespace animera::emulators
