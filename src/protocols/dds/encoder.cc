// SPDX-License-Identifier: MIT
#include "protocols/dds/encoder.h"

#include <cstring>
#include <vector>

#include "base/aligned_allocator.h"
#include "protocols/dds/pose_record.h"

namespace animera::dds {
namespace {

class PoseEncoder final : public EgressEncoder {
 public:
  PoseEncoder(const EncoderSetup& setup, size_t joints)
      : bytes_(RecordBytes(joints, setup.stream.size())), storage_(setup.slots * Stride()), views_(setup.slots) {
    for (size_t slot = 0; slot < setup.slots; ++slot) {
      uint8_t* record = storage_.data() + slot * Stride();
      PoseRecordHeader header;
      header.generation = setup.generation;
      header.root_joint = setup.table->root.target_joint;
      header.joints = static_cast<uint32_t>(joints);
      header.stream_bytes = static_cast<uint32_t>(setup.stream.size());
      std::memcpy(record, &header, sizeof header);
      Quat* rotations = reinterpret_cast<Quat*>(record + sizeof(PoseRecordHeader));
      for (size_t j = 0; j < joints; ++j) rotations[j] = kIdentityQuat;
      std::memcpy(rotations + joints, setup.stream.data(), setup.stream.size());
      views_[slot] = std::span<const uint8_t>(record, bytes_);
    }
  }

  size_t slots() const override { return views_.size(); }
  std::span<Quat> Rotations(size_t slot) override {
    return {reinterpret_cast<Quat*>(Record(slot) + sizeof(PoseRecordHeader)), Header(slot).joints};
  }
  void Encode(size_t slot, const FrameStamps& stamps, Vec3 root_translation) override {
    PoseRecordHeader& h = Header(slot);
    h.sequence = stamps.sequence;
    h.session = stamps.session;
    h.capture_time_ns = stamps.capture_time_ns;
    h.pose_time_ns = stamps.pose_time_ns != 0 ? stamps.pose_time_ns : stamps.capture_time_ns;
    h.server_receive_time_ns = stamps.server_receive_time_ns;
    h.timecode = timing::PackTimecode(stamps.timecode);
    h.root[0] = root_translation.x;
    h.root[1] = root_translation.y;
    h.root[2] = root_translation.z;
  }
  std::span<const std::span<const uint8_t>> Datagrams(size_t slot) const override { return {&views_[slot], 1}; }
  void StampSendTime(size_t slot, uint64_t now_ns) override { Header(slot).server_send_time_ns = now_ns; }

 private:
  // Each slot starts on a 16-byte boundary, so the kernel's rotations are aligned as it needs.
  size_t Stride() const { return (bytes_ + 15) & ~size_t{15}; }
  uint8_t* Record(size_t slot) { return storage_.data() + slot * Stride(); }
  PoseRecordHeader& Header(size_t slot) { return *reinterpret_cast<PoseRecordHeader*>(Record(slot)); }

  size_t bytes_;
  AlignedVector<uint8_t> storage_;
  std::vector<std::span<const uint8_t>> views_;
};

}  // namespace

Result<std::unique_ptr<EgressEncoder>> MakeEncoder(const EncoderSetup& setup) {
  const size_t joints = setup.table->target_joint_count;
  if (joints > kMaxJoints) {
    return MakeError("dds: character has " + std::to_string(joints) + " joints; a pose sample holds at most " + std::to_string(kMaxJoints));
  }
  if (setup.stream.size() > kMaxStreamBytes) {
    return MakeError("dds: stream name of " + std::to_string(setup.stream.size()) + " bytes; at most " + std::to_string(kMaxStreamBytes));
  }
  return std::unique_ptr<EgressEncoder>(new PoseEncoder(setup, joints));
}

}  // namespace animera::dds
