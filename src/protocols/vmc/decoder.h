// SPDX-License-Identifier: MIT
//
// VMC in: the server as a Marionette. Performer apps (Virtual Motion Capture, VSeeFace, XR Animator,
// webcam and VR trackers) send OSC bundles of /VMC/Ext/Bone/Pos, /VMC/Ext/Root/Pos and
// /VMC/Ext/Blend/Apply; each sender (address and port) becomes one source stream. Senders are followed
// in a bounded table (DecoderOptions): one streaming frames keeps its slot, one host holds at most a few,
// and a newcomer takes the slot of a sender silent for the timeout or completing no frames.
//
// Skeleton. By default the normalised humanoid VMC assumes: the bones the sender has sent, in Unity's
// humanoid hierarchy (a missing bone's children hang from its nearest present ancestor), offsets from
// the bones' positions, identity rest rotations, Unity space (left-handed, Y up, +Z forward, metres).
// The Hips' rest height is taken from the legs (the lowest bone at height 0), since its position is the
// root motion. A new bone, or an offset that moves by more than kOffsetTolerance, re-announces the
// skeleton (the engine rebuilds every retarget of the stream). With a configured skeleton (a sender
// that sends its model's own bone rotations), that skeleton is the stream's: bones are its joints by
// name, rotations are taken relative to its rest pose, converted from Unity space to its axes.
//
// Frames. A frame is complete at the end of a datagram once it has /VMC/Ext/Blend/Apply and as many
// bones as the sender's previous frame (the first frame: at Apply). Apply alone is not enough, because
// Virtual Motion Capture sends it before its last bundle (Root/Pos and the last bones); a frame that
// reaches its count without an Apply from a sender that sends one waits for it. For a sender that
// never sends Apply, the count alone completes a frame. A bone that arrives a second time always ends
// the frame before it (the next one has begun; the frame is complete without the bones it lacked), so a
// frame with fewer bones than the one before still goes out, one frame late. Bones missing from a
// frame keep their last value. The avatar root (/VMC/Ext/Root/Pos) is folded into the Hips.
// VMC carries no capture time: a pose's capture time is the arrival of the datagram that completed it;
// /VMC/Ext/T is kept per sender for diagnostics. Each sender's session is chosen when it is first
// seen, and its frames are numbered from 1.
//
// Malformed input: a datagram that is not valid OSC is dropped whole under its osc reason; within a
// valid one, unknown addresses, too few or wrong arguments, unknown bones and non-finite or non-unit
// values are ignored message by message, each counted. Known VMC addresses this decoder does not use
// (blend shape values, trackers, camera, settings) are ignored without a count.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "protocols/ingress.h"
#include "protocols/osc/osc.h"

namespace animera::vmc {

inline constexpr float kOffsetTolerance = 1e-3f;  // metres

struct DecoderOptions {
  std::string stream;                        // every sender's stream name; empty: "vmc:ADDRESS:PORT"
  std::shared_ptr<const Skeleton> skeleton;  // null: the normalised humanoid
  size_t max_senders = 16;                   // senders followed at once
  uint64_t sender_timeout_ns = 10'000'000'000ull;  // a sender silent this long makes room for a new one
  size_t max_senders_per_host = 4;           // of them from one IP address
};

// A sender that has completed no frame for this long may give its slot to a newcomer.
inline constexpr uint64_t kStreamingNs = 1'000'000'000;

class Decoder final : public IngressDecoder, private osc::Visitor {
 public:
  explicit Decoder(DecoderOptions options);
  ~Decoder() override;
  void Decode(Datagram& datagram, IngressSink& sink) override;

  struct SenderInfo {
    std::string stream;
    net::Endpoint address;
    uint64_t frames = 0;
    float time = 0.0f;     // the last /VMC/Ext/T
    bool applies = false;  // sends /VMC/Ext/Blend/Apply
  };
  std::vector<SenderInfo> Senders() const;
  // One line per sender: its stream, frames and last /VMC/Ext/T (VMC carries no capture time).
  std::string Summary() const override;

 private:
  struct Sender;
  void OnMessage(const osc::Message& message, osc::Arguments arguments) override;
  Sender* SenderFor(const Datagram& d, IngressSink& sink);
  void OnBone(std::string_view name, const float values[7]);
  // `late`: completed because the next frame began (SourcePose::late).
  void Complete(Sender& s, bool late = false);
  void Announce(Sender& s);

  DecoderOptions options_;
  std::unordered_map<std::string_view, int> skeleton_joints_;  // configured skeleton: name -> joint
  std::vector<std::unique_ptr<Sender>> senders_;
  // The datagram being read and where its events go.
  Sender* current_ = nullptr;
  bool refused_ = false;  // the datagram's sender is over the limit
  IngressSink* sink_ = nullptr;
  const Datagram* datagram_ = nullptr;
};

}  // namespace animera::vmc
