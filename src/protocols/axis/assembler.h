// SPDX-License-Identifier: MIT
//
// One sender's datagrams joined into whole frames. Axis Neuron on macOS splits a frame into a 1024-byte
// datagram and the rest (on Windows it sends one datagram); the string form may be split the same way
// and may carry several frames in one datagram. So, per sender socket:
//   - A datagram that begins with a binary header (FF DD ... FF EE at 62) starts a frame: whole (or
//     longer: the decoder judges it), it is handed on; shorter than its header says, it waits for the
//     datagrams that follow, whatever their first bytes, until the length is reached (a longer total
//     is kAxisLength). FF DD without the rest of a header is kAxisHeader.
//   - Any other datagram is text (IsTextByte, else kAxisNotAxis): each "||" ends a
//     frame, and text after the last one waits for the next datagram. A frame's text begins with its
//     avatar index, so text that starts with anything but a digit is not a frame (kAxisNotAxis for a
//     datagram's first, kAxisText after a terminator).
//   - A frame left waiting when a new one starts is dropped as kAxisIncomplete; one that would outgrow
//     kMaxPendingBytes as kAxisLength.
// The buffer is the assembler's own, fixed in size: Add allocates nothing.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "protocols/drop_reason.h"

namespace animera::axis {

// The longest frame waited for: a binary frame is at most 1504 bytes, a text frame of 360 floats
// printed as Axis Neuron prints them about 4 KiB.
inline constexpr size_t kMaxPendingBytes = 16384;

class FrameAssembler {
 public:
  class Consumer {
   public:
    // A whole binary frame, header and floats; valid during the call.
    virtual void OnBinaryFrame(std::span<const uint8_t> frame) = 0;
    // One text frame, everything before its terminator; valid during the call.
    virtual void OnTextFrame(std::string_view frame) = 0;
    virtual void OnDrop(DropReason reason) = 0;

   protected:
    ~Consumer() = default;
  };

  // Reads one datagram of this sender's, handing each frame it completes to `consumer`.
  void Add(std::span<const uint8_t> datagram, Consumer& consumer);
  // A frame is waiting for more datagrams.
  bool waiting() const { return waiting_ != Waiting::kNothing; }

 private:
  enum class Waiting : uint8_t { kNothing, kBinary, kText };
  void StartBinary(std::span<const uint8_t> datagram, Consumer& consumer);
  void ContinueBinary(std::span<const uint8_t> datagram, Consumer& consumer);
  // Splits text at its terminators; `buffered` when `text` is the buffer itself, `fresh` when it is a
  // datagram that continues nothing.
  void Text(std::string_view text, bool buffered, bool fresh, Consumer& consumer);
  void Abandon(Consumer& consumer);

  Waiting waiting_ = Waiting::kNothing;
  size_t size_ = 0;      // bytes in buffer_
  size_t expected_ = 0;  // kBinary: the frame's whole length
  std::array<uint8_t, kMaxPendingBytes> buffer_;
};

}  // namespace animera::axis
