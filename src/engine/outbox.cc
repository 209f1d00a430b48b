// SPDX-License-Identifier: MIT
#include "engine/outbox.h"

#include <algorithm>

namespace animera::engine {

Outbox::Outbox(Transmitter& transmitter, size_t capacity) : transmitter_(transmitter) { Reserve(capacity); }

void Outbox::Reserve(size_t capacity) {
  capacity = std::max<size_t>(capacity, 1);
  datagrams_.reserve(capacity);
  sent_.reserve(capacity);
  frames_.reserve(capacity);
}

void Outbox::Reply(std::span<const uint8_t> bytes, const net::Endpoint& to, uint8_t socket, bool keyed) {
  if (datagrams_.size() == datagrams_.capacity()) Flush();
  if (replies_used_ == replies_.size()) replies_.emplace_back();
  HeldReply& reply = replies_[replies_used_++];
  reply.bytes.assign(bytes.begin(), bytes.end());
  reply.to = to;
  datagrams_.push_back({reply.bytes, &reply.to, socket, keyed, false, false, 0});
}

void Outbox::Send() {
  const uint64_t send_ns = transmitter_.Now();
  for (const Frame& f : frames_) f.encoder->StampSendTime(f.slot, send_ns);
  sent_.assign(datagrams_.size(), 0);
  transmitter_.Transmit(datagrams_, sent_);
  for (size_t i = 0; i < datagrams_.size(); ++i) {
    const Outbound& o = datagrams_[i];
    if (!o.is_frame) continue;
    frame_whole_ = frame_whole_ && sent_[i];
    if (!o.ends_frame) continue;
    if (frame_whole_) {
      ++counts_.frames_out;
      if (send_ns >= o.receive_ns) counts_.server.Record(send_ns - o.receive_ns);
    } else {
      ++counts_.frames_failed;
    }
    frame_whole_ = true;
  }
  // The frame still being listed keeps its slot: its remaining datagrams come after this flush.
  const size_t done = frames_.size() - (frame_open_ ? 1 : 0);
  for (size_t i = 0; i < done; ++i) --*frames_[i].in_flight;
  frames_.erase(frames_.begin(), frames_.begin() + static_cast<ptrdiff_t>(done));
  datagrams_.clear();
  replies_used_ = 0;
}

}  // namespace animera::engine
