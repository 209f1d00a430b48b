// SPDX-License-Identifier: MIT
//
// The newest frame a subscriber kept, published by one writer (the receive thread) under a sequence
// lock (base/seqlock.h) and read by any number of threads without a lock: a reader whose copy overlapped
// a write copies again. Storage is sized once for kMaxJoints rotations, so neither side allocates.
#pragma once

#include <bit>
#include <cstdint>
#include <span>
#include <thread>
#include <vector>

#include "base/seqlock.h"
#include "math/quat.h"
#include "protocols/datagram.h"

namespace animera::client {

inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#else
  std::this_thread::yield();
#endif
}

class FrameStore {
 public:
  struct Header {
    uint64_t sequence = 0, capture_time_ns = 0, source_send_time_ns = 0, server_receive_time_ns = 0,
             server_send_time_ns = 0, client_receive_time_ns = 0;
    Vec3 root_position{0.0f};
    int32_t root_joint = -1;
    uint32_t retarget_generation = 0;
    uint32_t count = 0;  // rotations
    uint64_t source_session = 0;
    uint64_t pose_time_ns = 0;
    uint64_t kept_index = 0;  // the how-manyth frame kept, from 0
    uint64_t timecode = 0;    // timing::PackTimecode's word; 0: none
  };

  FrameStore() : lock_(kHeaderWords + Seqlock::WordsFor(kMaxJoints * sizeof(Quat))) {}

  // `rotations`: count * 16 bytes (x, y, z, w floats), any alignment.
  void Write(const Header& h, const uint8_t* rotations) {
    const uint64_t packed[kHeaderWords] = {
        h.sequence,
        h.capture_time_ns,
        h.source_send_time_ns,
        h.server_receive_time_ns,
        h.server_send_time_ns,
        h.client_receive_time_ns,
        Bits(h.root_position.x) | static_cast<uint64_t>(Bits(h.root_position.y)) << 32,
        Bits(h.root_position.z) | static_cast<uint64_t>(static_cast<uint32_t>(h.root_joint)) << 32,
        h.retarget_generation | static_cast<uint64_t>(h.count) << 32,
        h.source_session,
        h.pose_time_ns,
        h.kept_index,
        h.timecode,
    };
    lock_.BeginWrite();
    lock_.Store(0, std::as_bytes(std::span(packed)));
    lock_.Store(kHeaderWords, {reinterpret_cast<const std::byte*>(rotations), size_t{h.count} * sizeof(Quat)});
    lock_.EndWrite();
  }

  // False before the first Write. `rotations` is resized to the frame's count.
  bool Read(Header& h, std::vector<Quat>& rotations) const {
    for (;;) {
      uint64_t v = 0;
      if (!lock_.BeginRead(v)) {
        CpuRelax();
        continue;
      }
      if (v == 0) return false;
      uint64_t packed[kHeaderWords];
      lock_.Load(0, std::as_writable_bytes(std::span(packed)));
      // Checked before resizing, so a torn count never sizes the vector.
      if (!lock_.EndRead(v)) continue;
      const uint32_t count = static_cast<uint32_t>(packed[8] >> 32);
      rotations.resize(count);
      lock_.Load(kHeaderWords, std::as_writable_bytes(std::span(rotations)));
      if (!lock_.EndRead(v)) continue;
      h.sequence = packed[0];
      h.capture_time_ns = packed[1];
      h.source_send_time_ns = packed[2];
      h.server_receive_time_ns = packed[3];
      h.server_send_time_ns = packed[4];
      h.client_receive_time_ns = packed[5];
      h.root_position = Vec3(Float(packed[6]), Float(packed[6] >> 32), Float(packed[7]));
      h.root_joint = static_cast<int32_t>(static_cast<uint32_t>(packed[7] >> 32));
      h.retarget_generation = static_cast<uint32_t>(packed[8]);
      h.count = count;
      h.source_session = packed[9];
      h.pose_time_ns = packed[10];
      h.kept_index = packed[11];
      h.timecode = packed[12];
      return true;
    }
  }

 private:
  static constexpr size_t kHeaderWords = 13;
  static uint32_t Bits(float f) { return std::bit_cast<uint32_t>(f); }
  static float Float(uint64_t low) { return std::bit_cast<float>(static_cast<uint32_t>(low)); }

  Seqlock lock_;
};

}  // namespace animera::client
