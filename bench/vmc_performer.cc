// SPDX-License-Identifier: MIT
#include "vmc_performer.h"

#include <string>
#include <string_view>
#include <vector>

#include "protocols/osc/osc.h"

namespace animera::bench {
namespace {

constexpr size_t kMaxBundleBytes = 1200;
constexpr std::string_view kPos = "/VMC/Ext/Bone/Pos", kRoot = "/VMC/Ext/Root/Pos", kPose = "sfffffff";

// Bytes a message takes as an element of a bundle.
size_t ElementSize(std::string_view address, std::string_view tags, size_t variable = 0) {
  return osc::kElementPrefixSize + osc::MessageSize(address, tags, variable);
}

class VmcPerformer final : public emulators::Emulator {
 public:
  explicit VmcPerformer(const Skeleton& skeleton) : skeleton_(skeleton) {
    // Which bones each bundle carries, fixed by the skeleton: greedily as many as fit, the root first
    // and the frame's last three messages after the bones.
    const size_t tail = ElementSize("/VMC/Ext/OK", "i") + ElementSize("/VMC/Ext/T", "f") + ElementSize("/VMC/Ext/Blend/Apply", "");
    size_t used = osc::kBundleHeaderSize + ElementSize(kRoot, kPose, osc::StringSize("root"));
    first_bone_.push_back(0);
    for (size_t j = 0; j < skeleton_.size(); ++j) {
      const size_t bone = ElementSize(kPos, kPose, osc::StringSize(skeleton_[j].name));
      if (used + bone > kMaxBundleBytes) {
        first_bone_.push_back(j);
        used = osc::kBundleHeaderSize;
      }
      used += bone;
    }
    if (used + tail > kMaxBundleBytes) first_bone_.push_back(skeleton_.size());
    first_bone_.push_back(skeleton_.size());  // the end of the last bundle's bones
  }

  void Describe(emulators::Datagrams&) override {}

  void Encode(const emulators::Frame& frame, emulators::Datagrams& out) override {
    const size_t bundles = first_bone_.size() - 1;
    for (size_t b = 0; b < bundles; ++b) {
      std::vector<uint8_t>& bytes = out.Add();
      bytes.resize(kMaxBundleBytes);
      osc::Writer w(bytes);
      w.BeginBundle();
      if (b == 0) Pose(w, kRoot, "root", kIdentityQuat, Vec3(0.0f));
      for (size_t j = first_bone_[b]; j < first_bone_[b + 1]; ++j) {
        Pose(w, kPos, skeleton_[j].name, frame.rotations[j], skeleton_[j].parent < 0 ? frame.root_position : skeleton_[j].offset);
      }
      if (b + 1 == bundles) {
        w.BeginMessage("/VMC/Ext/OK", "i");
        w.AddInt(1);
        w.EndMessage();
        w.BeginMessage("/VMC/Ext/T", "f");
        w.AddFloat(static_cast<float>(static_cast<double>(frame.time_ns) * 1e-9));
        w.EndMessage();
        w.BeginMessage("/VMC/Ext/Blend/Apply", "");
        w.EndMessage();
      }
      w.EndBundle();
      bytes.resize(w.overflowed() ? 0 : w.size());
    }
  }

 private:
  static void Pose(osc::Writer& w, std::string_view address, std::string_view name, Quat q, Vec3 p) {
    w.BeginMessage(address, kPose);
    w.AddString(name);
    for (const float v : {p.x, p.y, p.z, q.x, q.y, q.z, q.w}) w.AddFloat(v);
    w.EndMessage();
  }

  const Skeleton skeleton_;
  std::vector<size_t> first_bone_;  // bundle b carries bones [first_bone_[b], first_bone_[b + 1])
};

}  // namespace

Result<std::unique_ptr<emulators::Emulator>> MakeVmcPerformer(const Skeleton& character, const emulators::Actor&) {
  for (size_t j = 0; j < character.size(); ++j) {
    if (character[j].name.find('\0') != std::string::npos) return MakeError("vmc: bone " + std::to_string(j) + "'s name holds a NUL");
  }
  return std::unique_ptr<emulators::Emulator>(std::make_unique<VmcPerformer>(character));
}

}  // namespace animera::bench
