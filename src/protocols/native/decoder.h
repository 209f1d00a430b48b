// SPDX-License-Identifier: MIT
//
// The native protocol as an ingress adapter: verified FlatBuffers datagrams (messages.h) in, poses,
// announcements and control requests out. Frames are read in place: a pose's rotations are the
// datagram's own bytes. Each listening port takes its own messages; a valid message sent to the other
// port is dropped as kWrongPort.
#pragma once

#include <flatbuffers/flatbuffers.h>

#include "protocols/control.h"
#include "protocols/ingress.h"

namespace animera::native {

enum class Port : uint8_t {
  kIngress,      // sources: SourceFrame, SkeletonAnnouncement
  kSubscribers,  // clients: Subscription, StatsRequest
};

// Acknowledgements and stats in the native protocol.
class ControlReplies final : public ControlEncoder {
 public:
  bool keyed() const override { return true; }
  void EncodeAck(const AckInfo& ack, std::vector<uint8_t>& out) const override;
  void EncodeStats(const StatsInfo& stats, std::vector<uint8_t>& out) const override;
  void EncodeChallenge(uint64_t request_id, std::span<const uint8_t> token, std::vector<uint8_t>& out) const override;

 private:
  // Reused: a token renewal comes with a subscriber's steady stream, and must allocate nothing. Only
  // the loop thread encodes.
  mutable flatbuffers::FlatBufferBuilder challenge_builder_{256};
};

class Decoder final : public IngressDecoder {
 public:
  // `frames`: the format subscribers on this port receive (kSubscribers).
  explicit Decoder(Port port, const OutputFormat* frames = nullptr) : port_(port), frames_(frames) {}
  bool serves_subscribers() const override { return port_ == Port::kSubscribers; }
  void Decode(Datagram& datagram, IngressSink& sink) override;

 private:
  void DecodeSubscription(Datagram& datagram, IngressSink& sink);

  Port port_;
  const OutputFormat* frames_;
  ControlReplies replies_;
};

}  // namespace animera::native
