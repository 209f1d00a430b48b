// SPDX-License-Identifier: MIT
#include "protocols/native/frame_encoder.h"

#include <vector>

#include "base/aligned_allocator.h"
#include "protocols/native/messages.h"
#include "protocols/native/output_description.h"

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
    t.add_pose_time_ns(0);
    // Room for a timecode only when the server is set to send one, so without it the bytes are as before.
    const fb::Timecode no_timecode(0, 0, 0, 0, 0, 0, false);
    if (setup.timecode) t.add_timecode(&no_timecode);
    b.Finish(t.Finish(), fb::TargetFrameIdentifier());
    // Every field is present and the buffers never move, so each field's address is found once; a frame
    // is then plain stores (FlatBuffers scalars are little-endian, as WriteScalar writes them). A slot
    // keeps its addresses next to its view, so a frame touches one small record besides the bytes.
    slots_.resize(setup.slots);
    for (Slot& slot : slots_) {
      slot.bytes.assign(b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize());
      slot.view = std::span<const uint8_t>(slot.bytes.data(), slot.bytes.size());
      fb::TargetFrame* frame = fb::GetMutableTargetFrame(slot.bytes.data());
      flatbuffers::Table* table = flatbuffers::GetMutableRoot<flatbuffers::Table>(slot.bytes.data());  // the same, untyped
      const auto at = [table](flatbuffers::voffset_t field) { return table->GetAddressOf(field); };
      slot.sequence = at(fb::TargetFrame::VT_SEQUENCE);
      slot.capture_time = at(fb::TargetFrame::VT_CAPTURE_TIME_NS);
      slot.source_send_time = at(fb::TargetFrame::VT_SOURCE_SEND_TIME_NS);
      slot.server_receive_time = at(fb::TargetFrame::VT_SERVER_RECEIVE_TIME_NS);
      slot.server_send_time = at(fb::TargetFrame::VT_SERVER_SEND_TIME_NS);
      slot.session = at(fb::TargetFrame::VT_SOURCE_SESSION);
      slot.pose_time = at(fb::TargetFrame::VT_POSE_TIME_NS);
      slot.root = frame->mutable_root_position();
      slot.timecode = frame->mutable_timecode();
      slot.rotations = std::span<Quat>(reinterpret_cast<Quat*>(frame->mutable_rotations()->data()), joints);
    }
    description_ = BuildOutputDescription(setup.stream, *setup.target, setup.generation, setup.table->root.target_joint);
  }

  size_t slots() const override { return slots_.size(); }

  std::span<Quat> Rotations(size_t slot) override { return slots_[slot].rotations; }

  void Encode(size_t slot, const FrameStamps& s, Vec3 root_translation) override {
    const Slot& f = slots_[slot];
    flatbuffers::WriteScalar(f.sequence, s.sequence);
    flatbuffers::WriteScalar(f.capture_time, s.capture_time_ns);
    flatbuffers::WriteScalar(f.source_send_time, s.source_send_time_ns);
    flatbuffers::WriteScalar(f.server_receive_time, s.server_receive_time_ns);
    flatbuffers::WriteScalar(f.session, s.session);
    flatbuffers::WriteScalar(f.pose_time, s.pose_time_ns != 0 ? s.pose_time_ns : s.capture_time_ns);
    f.root->mutate_x(root_translation.x);
    f.root->mutate_y(root_translation.y);
    f.root->mutate_z(root_translation.z);
    if (f.timecode != nullptr) *f.timecode = s.timecode ? ToWire(*s.timecode) : fb::Timecode(0, 0, 0, 0, 0, 0, false);
  }

  std::span<const std::span<const uint8_t>> Datagrams(size_t slot) const override { return {&slots_[slot].view, 1}; }

  void StampSendTime(size_t slot, uint64_t now_ns) override { flatbuffers::WriteScalar(slots_[slot].server_send_time, now_ns); }

  std::span<const uint8_t> Description() const override { return description_; }

 private:
  struct Slot {
    std::span<const uint8_t> view;
    uint8_t *sequence, *capture_time, *source_send_time, *server_receive_time, *server_send_time, *session, *pose_time;
    fb::Vec3* root;
    fb::Timecode* timecode;  // null: frames carry none
    std::span<Quat> rotations;
    AlignedVector<uint8_t> bytes;
  };
  std::vector<Slot> slots_;
  std::vector<uint8_t> description_;
};

}  // namespace

std::unique_ptr<EgressEncoder> MakeFrameEncoder(const EncoderSetup& setup) { return std::make_unique<FrameEncoder>(setup); }

}  // namespace animera::native
