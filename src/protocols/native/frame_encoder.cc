// SPDX-License-Identifier: MIT
#include "protocols/native/frame_encoder.h"

#include <vector>

#include "base/aligned_allocator.h"
#include "protocols/native/messages.h"

namespace animera::native {
namespace {

class FrameEncoder final : public EgressEncoder {
 public:
  explicit FrameEncoder(const EncoderSetup& setup) {
    // Every field is written (ForceDefaults) so each can be rewritten in place; the rotations are 64-byte
    // aligned in the buffer, and the buffer itself is, so the kernel's full-width stores never split a
    // cache line.
    flatbuffers::FlatBufferBuilder b(1024);
    b.ForceDefaults(true);
    const uint32_t joints = setup.table->target_joint_count;
    const auto name = b.CreateString(setup.stream);
    b.ForceVectorAlignment(joints, sizeof(fb::Quat), 64);
    fb::Quat* rotations = nullptr;
    const auto vector = b.CreateUninitializedVectorOfStructs<fb::Quat>(joints, &rotations);
    for (uint32_t j = 0; j < joints; ++j) rotations[j] = fb::Quat(0, 0, 0, 1);
    fb::TargetFrameBuilder t(b);
    t.add_stream(name);
    t.add_sequence(0);
    t.add_capture_time_ns(0);
    t.add_source_send_time_ns(0);
    t.add_server_receive_time_ns(0);
    t.add_server_send_time_ns(0);
    t.add_rotations(vector);
    const fb::Vec3 root(0, 0, 0);
    t.add_root_position(&root);
    t.add_root_joint(setup.table->root.target_joint);
    t.add_retarget_generation(setup.generation);
    t.add_source_session(0);
    b.Finish(t.Finish(), fb::TargetFrameIdentifier());
    frames_.assign(setup.slots, AlignedVector<uint8_t>(b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()));
    for (const AlignedVector<uint8_t>& f : frames_) views_.emplace_back(f.data(), f.size());
  }

  size_t slots() const override { return frames_.size(); }

  std::span<Quat> Rotations(size_t slot) override {
    fb::TargetFrame* t = fb::GetMutableTargetFrame(frames_[slot].data());
    return {reinterpret_cast<Quat*>(t->mutable_rotations()->data()), t->rotations()->size()};
  }

  void Encode(size_t slot, const FrameStamps& s, Vec3 root_translation) override {
    fb::TargetFrame* t = fb::GetMutableTargetFrame(frames_[slot].data());
    t->mutate_sequence(s.sequence);
    t->mutate_capture_time_ns(s.capture_time_ns);
    t->mutate_source_send_time_ns(s.source_send_time_ns);
    t->mutate_server_receive_time_ns(s.server_receive_time_ns);
    t->mutate_source_session(s.session);
    fb::Vec3* root = t->mutable_root_position();
    root->mutate_x(root_translation.x);
    root->mutate_y(root_translation.y);
    root->mutate_z(root_translation.z);
  }

  std::span<const std::span<const uint8_t>> Datagrams(size_t slot) const override { return {&views_[slot], 1}; }

  void StampSendTime(size_t slot, uint64_t now_ns) override {
    fb::GetMutableTargetFrame(frames_[slot].data())->mutate_server_send_time_ns(now_ns);
  }

 private:
  std::vector<AlignedVector<uint8_t>> frames_;
  std::vector<std::span<const uint8_t>> views_;
};

}  // namespace

std::unique_ptr<EgressEncoder> MakeFrameEncoder(const EncoderSetup& setup) { return std::make_unique<FrameEncoder>(setup); }

}  // namespace animera::native
