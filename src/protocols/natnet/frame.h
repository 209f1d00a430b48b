// SPDX-License-Identifier: MIT
//
// NAT_FRAMEOFDATA read in place: the whole layout checked once, the rigid bodies and skeletons kept as
// spans into the payload for the decoder to walk, everything else skipped. Allocation-free.
//
// Layout [NatNet SDK 4.3 PacketClient.cpp UnpackFrameData and its helpers; python_natnet
// MocapFrameMessage.py], each section a count and, from NatNet 4.1, an i32 byte count of its items:
//   i32 frame number; marker sets (name, i32 count, 3 x f32 each); legacy markers (3 x f32); rigid bodies;
//   skeletons (2.1+: i32 id, i32 bone count, a rigid-body record per bone, whose id is skeleton id << 16 |
//   bone id); assets (4.1+); labeled markers (2.3+); force plates (2.9+) and devices (2.11+) (i32 id, i32
//   channel count, per channel an i32 frame count and that many f32); then the suffix: (before 3.0) f32
//   latency, u32 timecode, u32 subframe, timestamp (f64 from 2.7, f32 before), (3.0+) three u64 camera
//   and transmit times, (4.1+, or wherever the bytes left say so) two u32 precision time stamps, i16 frame
//   params, i32 end-of-data tag.
// A rigid-body record: i32 id, 3 x f32 position, 4 x f32 rotation (x, y, z, w), (before 3.0) an i32 marker
// count, 3 x f32 per marker and (2.0+) an i32 id and an f32 size per marker, (2.0+) f32 mean error,
// (2.6+) i16 params (bit 0: tracked this frame). From 3.0 it is 38 bytes.
#pragma once

#include <cstdint>
#include <span>

#include "protocols/drop_reason.h"
#include "protocols/natnet/wire.h"
#include "timing/timecode.h"

namespace animera::natnet {

inline constexpr uint16_t kFrameRecording = 0x01;      // frame params: Motive is recording
inline constexpr uint16_t kFrameModelsChanged = 0x02;  // the tracked models changed: ask for definitions again

struct FrameView {
  int32_t number = 0;
  uint32_t rigid_bodies = 0;               // how many records `rigid_body_bytes` holds
  std::span<const uint8_t> rigid_body_bytes;
  uint32_t skeletons = 0;                  // each: i32 id, i32 bone count, the bones' records
  std::span<const uint8_t> skeleton_bytes;
  double timestamp = 0;                    // seconds, on Motive's clock
  uint32_t timecode = 0;                   // SMPTE, packed as SmpteTimecode reads it; 0: none
  uint32_t timecode_subframe = 0;
  uint16_t params = 0;
};

// The frame's SMPTE timecode as the NatNet SDK unpacks it (NatNet_DecodeTimecode: hours = timecode >> 24,
// minutes >> 16, seconds >> 8, frames the low byte, each 8 bits; the subframe a u32 of its own, not part
// of the label). Motive says no rate: the label counts at the server's. 0 is none: the SDK's sample reads
// the field only "for systems with an eSync and SMPTE timecode generator".
timing::SourceTimecode SmpteTimecode(uint32_t timecode);

// kNone, or kNatNetLayout for a payload that does not parse with `layout` to its last byte.
DropReason ParseFrame(std::span<const uint8_t> payload, const Layout& layout, FrameView& out);

struct BodyRecord {
  int32_t id = 0;
  Vec3 position{0.0f};
  Quat rotation = kIdentityQuat;
  bool tracked = true;  // before 2.6 nothing says otherwise
};

// The next record of a section ParseFrame has checked (so it fits).
BodyRecord ReadBody(Reader& r, const Layout& layout);

}  // namespace animera::natnet
