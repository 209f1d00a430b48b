// SPDX-License-Identifier: MIT
//
// The mocopi app's stream (docs/suits.md, "Sony mocopi"): little-endian TLV fields, a
// u32 length, a four-letter name and the value, nested for containers. A skeleton definition (head,
// sndf, skdf) 1821 bytes long for 27 bones and frames (head, sndf, fram) 1591 bytes long, as the app's
// are. Each bone's `tran` is its local rotation (x, y, z, w) and translation: the rest pose in skdf, the
// pose in fram.
#include <time.h>

#include <cstring>

#include "emulators/emulator.h"
#include "emulators/mocopi.h"

namespace animera::emulators {
namespace {

class Writer {
 public:
  explicit Writer(std::vector<uint8_t>& out) : out_(out) {}
  // Opens a container; Close(at) writes its length once its fields are in.
  size_t Open(const char name[5]) {
    const size_t at = out_.size();
    U32(0);
    out_.insert(out_.end(), name, name + 4);
    return at;
  }
  void Close(size_t at) {
    const uint32_t length = static_cast<uint32_t>(out_.size() - at - 8);
    std::memcpy(out_.data() + at, &length, 4);  // little-endian hosts only, as the build requires
  }
  template <typename T>
  void Field(const char name[5], const T& value) {
    const size_t at = Open(name);
    Raw(&value, sizeof value);
    Close(at);
  }
  void Text(const char name[5], std::string_view text) {
    const size_t at = Open(name);
    Raw(text.data(), text.size());
    Close(at);
  }
  void Transform(Quat q, Vec3 p) {
    const float v[7] = {q.x, q.y, q.z, q.w, p.x, p.y, p.z};
    const size_t at = Open("tran");
    Raw(v, sizeof v);
    Close(at);
  }

 private:
  void U32(uint32_t v) { Raw(&v, 4); }
  void Raw(const void* p, size_t n) {
    const auto* b = static_cast<const uint8_t*>(p);
    out_.insert(out_.end(), b, b + n);
  }
  std::vector<uint8_t>& out_;
};

class Mocopi final : public Emulator {
 public:
  Mocopi(const Skeleton& skeleton, uint16_t port) : skeleton_(skeleton), port_(port) {
    timespec now{};
    ::clock_gettime(CLOCK_REALTIME, &now);
    start_unix_ = static_cast<double>(now.tv_sec) + static_cast<double>(now.tv_nsec) * 1e-9;
  }

  void Describe(Datagrams& out) override {
    Writer w(out.Add());
    Header(w);
    const size_t skdf = w.Open("skdf"), bons = w.Open("bons");
    for (size_t j = 0; j < skeleton_.size(); ++j) {
      const size_t bndt = w.Open("bndt");
      w.Field("bnid", static_cast<uint16_t>(j));
      w.Field("pbid", static_cast<uint16_t>(skeleton_[j].parent < 0 ? 0xFFFF : skeleton_[j].parent));
      w.Transform(skeleton_[j].rest_rotation, skeleton_[j].offset);
      w.Close(bndt);
    }
    w.Close(bons);
    w.Close(skdf);
  }

  void Encode(const Frame& frame, Datagrams& out) override {
    Writer w(out.Add());
    Header(w);
    const size_t fram = w.Open("fram");
    w.Field("fnum", static_cast<uint32_t>(frame.index + 1));
    w.Field("time", static_cast<uint32_t>(frame.time_ns / 1'000'000));
    w.Field("uttm", start_unix_ + static_cast<double>(frame.time_ns) * 1e-9);
    const size_t btrs = w.Open("btrs");
    for (size_t j = 0; j < skeleton_.size(); ++j) {
      const size_t btdt = w.Open("btdt");
      w.Field("bnid", static_cast<uint16_t>(j));
      w.Transform(frame.rotations[j], j == 0 ? frame.root_position : skeleton_[j].offset);
      w.Close(btdt);
    }
    w.Close(btrs);
    w.Close(fram);
  }

 private:
  void Header(Writer& w) const {
    const size_t head = w.Open("head");
    w.Text("ftyp", "sony motion format");
    w.Field("vrsn", static_cast<uint8_t>(1));
    w.Close(head);
    const size_t sndf = w.Open("sndf");
    const uint16_t ipad[4] = {127, 0, 0, 1};  // the phone's address as four u16 octets, as one public sender writes it
    w.Field("ipad", ipad);
    w.Field("rcvp", port_);
    w.Close(sndf);
  }

  const Skeleton skeleton_;
  uint16_t port_;
  double start_unix_ = 0;
};

}  // namespace

Result<std::unique_ptr<Emulator>> MakeMocopi(const Skeleton& skeleton, const Actor&) {
  if (skeleton.size() > 0xFFFF) return MakeError("mocopi: " + skeleton.name() + " has more bones than a u16 numbers");
  return std::unique_ptr<Emulator>(std::make_unique<Mocopi>(skeleton, kMocopiPort));
}

}  // namespace animera::emulators
