// SPDX-License-Identifier: MIT
//
// One retargeted frame as the dds encoder leaves it in its slot and the publisher reads it on its own
// thread: a header, the character's rotations (x, y, z, w), then the stream's name. It never leaves the
// process (on the wire a frame is the Pose of protocol/pose.idl, in DDS's CDR), so it is plain memory.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>

#include "math/quat.h"

namespace animera::dds {

struct alignas(16) PoseRecordHeader {
  uint64_t sequence = 0;
  uint64_t session = 0;
  uint64_t pose_time_ns = 0;  // source clock: the instant the pose is
  uint64_t capture_time_ns = 0;
  uint64_t server_receive_time_ns = 0;
  uint64_t server_send_time_ns = 0;
  uint32_t generation = 0;
  int32_t root_joint = -1;
  float root[3] = {0, 0, 0};
  uint32_t joints = 0;
  uint32_t stream_bytes = 0;
  uint64_t timecode = 0;  // timing::PackTimecode's word; 0: none
};

// Limits of a record, so the publisher's ring holds any the encoder makes.
inline constexpr size_t kMaxJoints = 1024;
inline constexpr size_t kMaxStreamBytes = 255;
inline constexpr size_t kMaxRecordBytes = sizeof(PoseRecordHeader) + kMaxJoints * sizeof(Quat) + kMaxStreamBytes;

inline constexpr size_t RecordBytes(size_t joints, size_t stream_bytes) {
  return sizeof(PoseRecordHeader) + joints * sizeof(Quat) + stream_bytes;
}

// A record's parts: the header copied out (a record in a ring need not be aligned), the rest read in
// place; false when `bytes` is not a whole record.
struct PoseRecordView {
  PoseRecordHeader header;
  std::span<const Quat> rotations;
  std::string_view stream;
};
inline bool ReadRecord(std::span<const uint8_t> bytes, PoseRecordView& view) {
  if (bytes.size() < sizeof(PoseRecordHeader)) return false;
  std::memcpy(&view.header, bytes.data(), sizeof view.header);
  if (bytes.size() != RecordBytes(view.header.joints, view.header.stream_bytes)) return false;
  view.rotations = {reinterpret_cast<const Quat*>(bytes.data() + sizeof(PoseRecordHeader)), view.header.joints};
  view.stream = {reinterpret_cast<const char*>(bytes.data() + sizeof(PoseRecordHeader) + view.header.joints * sizeof(Quat)),
                 view.header.stream_bytes};
  return true;
}

}  // namespace animera::dds
