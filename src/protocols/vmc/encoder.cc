// SPDX-License-Identifier: MIT
#include "protocols/vmc/encoder.h"

#include <optional>
#include <vector>

#include "base/aligned_allocator.h"
#include "protocols/osc/osc.h"

namespace animera::vmc {
namespace {

constexpr std::string_view kBonePos = "/VMC/Ext/Bone/Pos";
constexpr std::string_view kRootPos = "/VMC/Ext/Root/Pos";
constexpr std::string_view kPoseTags = "sfffffff";

// Where one bone's floats sit in a slot's bytes.
struct BoneFloats {
  size_t position[3];
  size_t rotation[4];
};

// The layout shared by every slot: message order, bundle boundaries, float offsets.
struct Layout {
  std::vector<size_t> bundle_ends;  // byte offset after each bundle, in the slot's buffer
  std::vector<BoneFloats> bones;    // per target joint
  size_t time = 0;                  // the float of /VMC/Ext/T
  std::vector<uint8_t> bytes;       // the first slot's bytes; the others start as copies
};

class Encoder final : public EgressEncoder {
 public:
  Encoder(const EncoderSetup& setup, Layout layout, AxisChange change)
      : layout_(std::move(layout)), change_(change),
        root_joint_(setup.table->root.target_joint), time_origin_ns_(setup.time_origin_ns) {
    const size_t joints = setup.table->target_joint_count;
    for (size_t s = 0; s < setup.slots; ++s) {
      Slot& slot = slots_.emplace_back();
      slot.bytes = layout_.bytes;
      slot.rotations.assign(joints, kIdentityQuat);
      size_t start = 0;
      for (size_t end : layout_.bundle_ends) {
        slot.datagrams.emplace_back(slot.bytes.data() + start, end - start);
        start = end;
      }
    }
  }

  size_t slots() const override { return slots_.size(); }
  std::span<Quat> Rotations(size_t slot) override { return slots_[slot].rotations; }

  void Encode(size_t index, const FrameStamps& stamps, Vec3 root_translation) override {
    Slot& slot = slots_[index];
    uint8_t* bytes = slot.bytes.data();
    for (size_t j = 0; j < layout_.bones.size(); ++j) {
      const BoneFloats& at = layout_.bones[j];
      const Quat q = change_.Rotation(slot.rotations[j]);
      osc::Writer::PutFloat(bytes + at.rotation[0], q.x);
      osc::Writer::PutFloat(bytes + at.rotation[1], q.y);
      osc::Writer::PutFloat(bytes + at.rotation[2], q.z);
      osc::Writer::PutFloat(bytes + at.rotation[3], q.w);
    }
    if (root_joint_ >= 0) {
      const BoneFloats& at = layout_.bones[static_cast<size_t>(root_joint_)];
      const Vec3 p = change_.Position(root_translation);
      for (int k = 0; k < 3; ++k) osc::Writer::PutFloat(bytes + at.position[k], p[k]);
    }
    // The pose's own instant on the server's clock: the receive time for a frame sent as it came.
    const uint64_t pose_at = stamps.pose_server_time_ns != 0 ? stamps.pose_server_time_ns : stamps.server_receive_time_ns;
    const uint64_t since = pose_at > time_origin_ns_ ? pose_at - time_origin_ns_ : 0;
    osc::Writer::PutFloat(bytes + layout_.time, static_cast<float>(static_cast<double>(since) * 1e-9));
  }

  std::span<const std::span<const uint8_t>> Datagrams(size_t slot) const override { return slots_[slot].datagrams; }

 private:
  struct Slot {
    std::vector<uint8_t> bytes;
    AlignedVector<Quat> rotations;
    std::vector<std::span<const uint8_t>> datagrams;
  };
  Layout layout_;
  AxisChange change_;
  int32_t root_joint_;
  uint64_t time_origin_ns_;
  std::vector<Slot> slots_;
};

// Lays the messages out in bundles of at most kMaxBundleBytes, writing rest values.
class LayoutWriter {
 public:
  explicit LayoutWriter(Layout& layout) : layout_(layout) {}

  // Starts a new bundle when a message of `bytes` does not fit in the current one.
  void Fit(size_t bytes) {
    const size_t element = bytes + osc::kElementPrefixSize;
    if (open_ && used_ + element > kMaxBundleBytes) Close();
    if (osc::kBundleHeaderSize + element > kMaxBundleBytes) failed_ = true;  // a message no bundle can hold
    if (!open_) {
      buffer_.assign(kMaxBundleBytes, 0);
      writer_.emplace(std::span<uint8_t>(buffer_));
      writer_->BeginBundle(osc::kImmediately);
      used_ = osc::kBundleHeaderSize;
      open_ = true;
    }
    used_ += element;
  }
  osc::Writer& writer() { return *writer_; }
  size_t base() const { return layout_.bytes.size(); }  // the current bundle's offset in the slot
  // Closes the last bundle; fails when any message did not fit in one.
  Status Finish() {
    Close();
    if (failed_) return MakeError("a VMC message does not fit in a bundle of " + std::to_string(kMaxBundleBytes) + " bytes");
    return Ok{};
  }

 private:
  void Close() {
    if (!open_) return;
    writer_->EndBundle();
    failed_ = failed_ || writer_->overflowed();
    const std::span<const uint8_t> b = writer_->bytes();
    layout_.bytes.insert(layout_.bytes.end(), b.begin(), b.end());
    layout_.bundle_ends.push_back(layout_.bytes.size());
    open_ = false;
  }

  Layout& layout_;
  std::vector<uint8_t> buffer_;
  std::optional<osc::Writer> writer_;
  size_t used_ = 0;
  bool open_ = false;
  bool failed_ = false;
};

}  // namespace

Result<std::unique_ptr<EgressEncoder>> MakeEncoder(const EncoderSetup& setup) {
  const Skeleton& target = *setup.target;
  const AxisChange change = AxisChange::Between(target.axes(), kUnityAxes);
  Layout layout;
  LayoutWriter out(layout);
  const auto pose = [&](std::string_view address, std::string_view name, Vec3 p, Quat q) {
    out.Fit(osc::MessageSize(address, kPoseTags, osc::StringSize(name)));
    osc::Writer& w = out.writer();
    w.BeginMessage(address, kPoseTags);
    w.AddString(name);
    BoneFloats at{};
    for (int k = 0; k < 3; ++k) at.position[k] = out.base() + w.AddFloat(p[k]);
    const Quat r = change.Rotation(q);  // a rest value until the first frame
    for (int k = 0; k < 4; ++k) at.rotation[k] = out.base() + w.AddFloat((&r.x)[k]);
    w.EndMessage();
    return at;
  };
  pose(kRootPos, "root", Vec3(0.0f), kIdentityQuat);
  for (size_t j = 0; j < target.size(); ++j) layout.bones.push_back(pose(kBonePos, target[j].name, change.Position(target[j].offset), target[j].rest_rotation));

  out.Fit(osc::MessageSize("/VMC/Ext/OK", "i"));
  out.writer().BeginMessage("/VMC/Ext/OK", "i");
  out.writer().AddInt(1);
  out.writer().EndMessage();
  out.Fit(osc::MessageSize("/VMC/Ext/T", "f"));
  out.writer().BeginMessage("/VMC/Ext/T", "f");
  layout.time = out.base() + out.writer().AddFloat(0.0f);
  out.writer().EndMessage();
  // Apply last: receivers that push a frame only on Apply then see every bone of it.
  out.Fit(osc::MessageSize("/VMC/Ext/Blend/Apply", ""));
  out.writer().BeginMessage("/VMC/Ext/Blend/Apply", "");
  out.writer().EndMessage();
  if (Status s = out.Finish(); !s) return MakeError("character '" + target.name() + "': " + s.message());
  return std::unique_ptr<EgressEncoder>(std::make_unique<Encoder>(setup, std::move(layout), change));
}

}  // namespace animera::vmc
