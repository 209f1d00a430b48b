// SPDX-License-Identifier: MIT
//
// Sony mocopi in: the phone app's UDP stream (docs/suits.md, "Sony mocopi"). Little-endian TLV fields
// (a u32 length, a four-letter name, the value; containers hold fields). A skeleton definition (skdf)
// comes first and every few seconds after; each frame (fram) carries every bone's local rotation and
// translation.
//
// Streams. The app streams one avatar per destination port and carries no name, so each sender host
// is one stream, "mocopi:ADDRESS" (or the listener's `stream NAME`): the name survives the app's
// restarts, which come from a new source port. A new source port, a frame number that goes backwards
// or a definition that changes is a restart (a new session); the skeleton is re-announced when the
// definition changes. At most max_senders hosts are followed; one silent for sender_timeout_ns makes room.
//
// Skeleton: the definition's bones in id order, named by Sony's bone table (rig/mocopi_skeleton.h), the
// root's parent id 0xFFFF, offsets and rest rotations from each bone's `tran`, mocopi axes (Y up,
// right-handed, facing +Z, metres). A frame's rotations are full local rotations; the root's
// translation is root motion. Frames before the sender's first definition are dropped (unknown stream).
//
// Frame path: Decode reads in place and allocates nothing once a sender's definition has been read.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "protocols/ingress.h"
#include "protocols/source_slots.h"

namespace animera::mocopi {

struct DecoderOptions {
  std::string stream;                               // every sender's stream name; empty: "mocopi:ADDRESS"
  size_t max_senders = 16;                          // hosts followed at once
  uint64_t sender_timeout_ns = 10'000'000'000ull;   // a host silent this long makes room for a new one
};

class Decoder final : public IngressDecoder {
 public:
  explicit Decoder(DecoderOptions options = {});
  void Decode(Datagram& datagram, IngressSink& sink) override;
  // One line per sender: its stream, address, frames and bones.
  std::string Summary() const override;

 private:
  struct Sender {
    std::string stream;
    uint16_t port = 0;            // the sender's source port: another one is the app restarted
    uint64_t definition = 0;      // fingerprint of the last definition read; 0: none yet
    Skeleton skeleton;
    std::vector<Quat> rotations;  // the frame being decoded
    std::vector<uint8_t> seen;    // bones present in it
    uint64_t last_frame = 0;      // the last frame number accepted
    uint64_t frames = 0;
  };
  using Senders = SourceSlots<net::Endpoint, Sender>;
  void OnDefinition(Senders::Slot& slot, std::span<const uint8_t> bones, const Datagram& d, IngressSink& sink);
  void OnFrame(Senders::Slot& slot, std::span<const uint8_t> frame, Datagram& d, IngressSink& sink);

  DecoderOptions options_;
  Senders senders_;
};

}  // namespace animera::mocopi
