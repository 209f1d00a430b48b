// SPDX-License-Identifier: MIT
//
// The binary form of Axis Neuron's BVH broadcast: a 64-byte little-endian header, then DataCount f32
// values (channels.h). Two header layouts are published and both are read:
//
//   offset  "sdk" (Noitom NeuronDataReader BvhDataHeader)   "v11" (Axis Neuron 3.8 manual, p. 82)
//   0       u16 0xDDFF (bytes FF DD)                        u16 0xDDFF
//   2       u8[4] version: build, revision, minor, major    u8[4] version (00 00 01 01 = 1.1.0.0)
//   6       u32 DataCount                                    u16 DataCount
//   8       (DataCount's high half: 00 00)                   u8 WithDisp, u8 WithReference
//   10      u32 WithDisp                                     u32 AvatarIndex
//   14      u32 WithReference                                char[32] AvatarName
//   18      u32 AvatarIndex
//   22      char[32] AvatarName
//   46                                                       u32 FrameIndex
//   50                                                       u32 reserved x 3
//   54      u32 reserved x 2
//   62      u16 0xEEFF (bytes FF EE)                        u16 0xEEFF
//
// Bytes 8-9 tell them apart: the flags (each 0 or 1) in v11, zero in sdk. Both zero is either sdk or a
// v11 frame without displacement or reference; it is read as sdk when the sdk flags at 10 and 14 are
// BOOLs that agree with DataCount, else as v11. The flags must agree with DataCount, which with the
// frame's length (64 + 4 DataCount) is what the values are read by. Only data version 1.x is read.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "protocols/axis/frame.h"
#include "protocols/drop_reason.h"

namespace animera::axis {

inline constexpr size_t kHeaderBytes = 64;

// Whether `bytes` begins with the binary form's first token (FF DD).
bool StartsBinary(std::span<const uint8_t> bytes);

// The whole frame's length a header announces, 64 + 4 DataCount; `header` holds at least 8 bytes.
size_t BinaryFrameLength(std::span<const uint8_t> header);

// Checks a header (its first kHeaderBytes bytes) for `bones` bones, and fills `frame`'s form, avatar,
// frame number and layout: kAxisHeader (tokens, or flags that are not BOOLs or disagree with DataCount),
// kAxisVersion, kJointCountMismatch (a DataCount that fits no layout), or kNone.
DropReason ReadBinaryHeader(std::span<const uint8_t> header, size_t bones, Frame& frame);

// A whole frame: the header as above, then exactly DataCount floats (else kAxisLength), copied into
// `values` (at least kMaxValues), which `frame.values` then views. Allocation-free.
DropReason ReadBinaryFrame(std::span<const uint8_t> bytes, size_t bones, std::span<float> values, Frame& frame);

}  // namespace animera::axis
