// SPDX-License-Identifier: MIT
#include "tools/replay_sessions.h"

#include <cstring>
#include <random>
#include <string_view>

#include "protocols/native/messages.h"

namespace animera::tools {
namespace {

// The splitmix64 finaliser: each step (xor with a right shift, multiplication by an odd constant) is
// invertible, so the whole is a bijection of 64-bit values that scatters neighbouring inputs.
uint64_t Mix(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

// Where the root table's session field is in `datagram`, or 0 when the field is absent. The datagram
// has been verified, so the root offset, the vtable and the field (8 bytes) are within it.
size_t SessionOffset(std::span<const uint8_t> datagram, flatbuffers::voffset_t field) {
  const auto* table = flatbuffers::GetRoot<flatbuffers::Table>(datagram.data());
  const flatbuffers::voffset_t in_table = table->GetOptionalFieldOffset(field);
  if (in_table == 0) return 0;
  return static_cast<size_t>(reinterpret_cast<const uint8_t*>(table) - datagram.data()) + in_table;
}

std::string_view View(const flatbuffers::String* s) { return {s->data(), s->size()}; }

// The builder starts large enough for any datagram's message, so rebuilding a frame never grows it.
constexpr size_t kBuilderBytes = kMaxDatagram + 16 * 1024;

}  // namespace

SessionRewriter::SessionRewriter() : copy_(kMaxDatagram), builder_(kBuilderBytes) {}

uint64_t SessionRewriter::Map(uint64_t recorded_session) const { return Mix(recorded_session ^ key_); }

std::span<const uint8_t> SessionRewriter::Rewrite(std::span<const uint8_t> recorded) {
  const native::Inspection inspection = native::Inspect(recorded);
  if (inspection.drop != DropReason::kNone) return recorded;
  flatbuffers::voffset_t field = 0;
  if (inspection.kind == native::MessageKind::kSourceFrame) {
    field = fb::SourceFrame::VT_SESSION;
  } else if (inspection.kind == native::MessageKind::kSkeletonAnnouncement) {
    field = fb::SkeletonAnnouncement::VT_SESSION;
  } else {
    return recorded;
  }
  if (const size_t at = SessionOffset(recorded, field); at != 0) return Overwrite(recorded, at);
  return inspection.kind == native::MessageKind::kSourceFrame ? RebuildFrame(recorded) : RebuildAnnouncement(recorded);
}

std::span<const uint8_t> SessionRewriter::Overwrite(std::span<const uint8_t> recorded, size_t at) {
  std::memcpy(copy_.data(), recorded.data(), recorded.size());
  uint64_t session = 0;
  std::memcpy(&session, recorded.data() + at, sizeof session);
  session = flatbuffers::EndianScalar(Map(flatbuffers::EndianScalar(session)));
  std::memcpy(copy_.data() + at, &session, sizeof session);
  ++overwritten_;
  return std::span<const uint8_t>(copy_).first(recorded.size());
}

std::span<const uint8_t> SessionRewriter::RebuildFrame(std::span<const uint8_t> recorded) {
  const auto* frame = flatbuffers::GetRoot<fb::SourceFrame>(recorded.data());
  native::SourceFrameFields fields;
  fields.stream = View(frame->stream());
  fields.sequence = frame->sequence();
  fields.session = Map(frame->session());
  fields.capture_time_ns = frame->capture_time_ns();
  fields.send_time_ns = frame->send_time_ns();
  fields.root_position = native::ToVec3(frame->root_position());
  native::BuildSourceFrame(builder_, fields, native::Rotations(*frame));
  if (builder_.GetSize() > kMaxDatagram) {
    ++kept_;
    return recorded;
  }
  ++rebuilt_;
  return native::Bytes(builder_);
}

std::span<const uint8_t> SessionRewriter::RebuildAnnouncement(std::span<const uint8_t> recorded) {
  const auto* announcement = flatbuffers::GetRoot<fb::SkeletonAnnouncement>(recorded.data());
  Result<Skeleton> skeleton = native::ReadSkeleton(*announcement->skeleton(), "replay");
  if (!skeleton) {
    ++kept_;
    return recorded;
  }
  native::BuildSkeletonAnnouncement(builder_, View(announcement->stream()), Map(announcement->session()), *skeleton);
  if (builder_.GetSize() > kMaxDatagram) {
    ++kept_;
    return recorded;
  }
  ++rebuilt_;
  return native::Bytes(builder_);
}

uint64_t NewPassKey(uint64_t previous) {
  std::random_device device;
  for (;;) {
    const uint64_t key = (uint64_t{device()} << 32) ^ device();
    if (key != previous) return key;
  }
}

}  // namespace animera::tools
