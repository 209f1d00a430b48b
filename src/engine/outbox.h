// SPDX-License-Identifier: MIT
//
// The outbox: what an engine call leaves to send, handed to the shell's Transmitter when it fills and
// when the call ends, and each frame credited once it has gone. The engine writes into it and never
// sends; the shell sends and never reaches into the engine.
//
// A frame is an encoder slot whose datagrams go to each recipient of an output. The slot keeps its bytes
// until the frame has gone: BeginFrame counts it in the output's `in_flight`, and Flush counts it out
// once the transmitter has taken its datagrams. A flush in the middle of a frame (the outbox filled while
// its datagrams were being listed) keeps that frame's slot counted for the datagrams still to come.
//
// Frame path: BeginFrame, PushFrame, EndFrame and Flush allocate nothing once the outbox has its
// capacity, throw nothing and never block (the transmitter's sends do not wait: a full socket buffer is
// a datagram not sent, counted). Replies are control traffic and may allocate.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <span>
#include <vector>

#include "base/latency_histogram.h"
#include "net/endpoint.h"
#include "protocols/egress.h"

namespace animera::engine {

// Outbound::socket of a destination's datagrams: the shell sends them from a socket of its own that can
// reach any interface, whatever the subscriber sockets are bound to.
inline constexpr uint8_t kDestinationSocket = 0xFF;

// A datagram to send from the subscriber socket `socket` (or kDestinationSocket). Its bytes live in an
// encoder's slot or in the outbox (a reply), and its address in the output's recipient list or in the
// outbox, until the flush that sends it returns.
struct Outbound {
  std::span<const uint8_t> bytes;
  const net::Endpoint* to = nullptr;
  uint8_t socket = 0;
  bool keyed = false;       // a shared key tags it: a property of its format (OutputFormat::keyed, ControlEncoder::keyed)
  bool is_frame = false;    // part of a retargeted frame
  bool ends_frame = false;  // the last datagram of that frame for this address
  uint64_t receive_ns = 0;  // is_frame: when the source frame arrived (or the clock tick that made it)
};

// The shell's sending.
class Transmitter {
 public:
  // The send time stamped into frames that carry one, read just before Transmit.
  virtual uint64_t Now() = 0;
  // Sends every datagram and sets sent[i] when the socket took datagrams[i]. Must not call the engine.
  virtual void Transmit(std::span<const Outbound> datagrams, std::span<char> sent) = 0;

 protected:
  ~Transmitter() = default;
};

// What left, counted as it left.
struct SendCounts {
  uint64_t frames_out = 0;     // frames sent whole, one per address
  uint64_t frames_failed = 0;  // frames the socket did not take whole (DropReason::kSendFailed)
  LatencyHistogram server;     // receive -> send, per frame sent whole
};

class Outbox {
 public:
  // `capacity`: datagrams listed before the outbox sends what it holds.
  Outbox(Transmitter& transmitter, size_t capacity);
  Outbox(const Outbox&) = delete;
  Outbox& operator=(const Outbox&) = delete;

  // Grows the capacity (control path); never shrinks it.
  void Reserve(size_t capacity);

  // A frame in `slot` of `encoder`: its datagrams are listed with PushFrame until EndFrame.
  // `in_flight` (the output's count of slots waiting to be sent) is incremented now and decremented
  // once the frame has gone; it must outlive the frame's flush.
  void BeginFrame(EgressEncoder& encoder, size_t slot, size_t& in_flight) {
    ++in_flight;
    frames_.push_back({&encoder, slot, &in_flight});
    frame_open_ = true;
  }
  // The frame's datagrams once more, to `to`, which must stay where it is until the frame is sent (the
  // engine flushes before any control event changes a recipient list). Sends what the outbox holds
  // first when it is full. Inline:
  // it runs once per address of every frame. Each entry is written in place (a temporary copied in
  // costs a store-forwarding stall per datagram).
  void PushFrame(std::span<const std::span<const uint8_t>> datagrams, const net::Endpoint& to, uint8_t socket, bool keyed,
                 uint64_t receive_ns) {
    const size_t count = datagrams.size();
    for (size_t i = 0; i < count; ++i) {
      if (datagrams_.size() == datagrams_.capacity()) Flush();
      Outbound& o = datagrams_.emplace_back();
      o.bytes = datagrams[i];
      o.to = &to;
      o.socket = socket;
      o.keyed = keyed;
      o.is_frame = true;
      o.ends_frame = i + 1 == count;
      o.receive_ns = receive_ns;
    }
  }
  void EndFrame() { frame_open_ = false; }
  // A datagram that is not a frame and whose bytes and address stay where they are until the flush
  // that sends it (a multicast group's in-band description: its encoder's bytes, its recipient's
  // address). Allocates nothing once the outbox has its capacity.
  void PushDatagram(std::span<const uint8_t> bytes, const net::Endpoint& to, uint8_t socket, bool keyed) {
    if (datagrams_.size() == datagrams_.capacity()) Flush();
    Outbound& o = datagrams_.emplace_back();
    o.bytes = bytes;
    o.to = &to;
    o.socket = socket;
    o.keyed = keyed;
  }

  // An answer to a control request; the outbox keeps a copy of its bytes until they are sent, in a
  // buffer it reuses, so that steady replies (token renewals) allocate nothing.
  void Reply(std::span<const uint8_t> bytes, const net::Endpoint& to, uint8_t socket, bool keyed);

  // Sends everything listed: the frames' send time is stamped, the transmitter sends, each frame sent
  // whole to an address is counted and timed, the rest counted as failures. A no-op when empty.
  void Flush() {
    if (!datagrams_.empty()) Send();
  }

  bool empty() const { return datagrams_.empty(); }
  const SendCounts& counts() const { return counts_; }

 private:
  struct Frame {
    EgressEncoder* encoder;
    size_t slot;
    size_t* in_flight;
  };
  void Send();

  Transmitter& transmitter_;
  std::vector<Outbound> datagrams_;
  std::vector<char> sent_;
  std::vector<Frame> frames_;  // slots with datagrams in datagrams_
  bool frame_open_ = false;    // the last of frames_ is still being listed
  bool frame_whole_ = true;    // every datagram so far of the frame being credited was sent
  struct HeldReply {
    std::vector<uint8_t> bytes;
    net::Endpoint to;
  };
  // Each reply's bytes and address, at a fixed place (a deque grown at its end does not move them);
  // the first `replies_used_` wait to be sent, the rest keep their buffers for the next ones.
  std::deque<HeldReply> replies_;
  size_t replies_used_ = 0;
  SendCounts counts_;
};

}  // namespace animera::engine
