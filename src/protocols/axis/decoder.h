// SPDX-License-Identifier: MIT
//
// Noitom Axis Neuron (and Axis Studio) in: the BVH broadcast over UDP (docs/suits.md, "Noitom Axis
// Neuron and Axis Studio"), binary (binary_frame.h, either header layout) or text (text_frame.h), with
// or without displacement and the reference bone (channels.h), a frame split over datagrams joined
// again (assembler.h).
//
// Streams. Axis Neuron sends every avatar over one socket and names each in every frame, so each avatar
// of a sender host is one stream, "axis:NAME" (the avatar's name; its index where the name is empty or
// not printable ASCII). The stream's skeleton is announced before its first frame, again with every new
// session, and every announce_interval_ns while frames come: the built-in "axis" character
// (rig/axis_skeleton.h) or the listener's `skeleton FILE`, the performer's BVH export (CheckSkeleton).
// Sessions. An avatar's first frame starts one; so does a frame from another source port of its host
// (Axis Neuron started again), a frame number (v11 header) that goes backwards other than by wrapping
// around, and, for the forms without a frame number (sdk header, text), a frame after restart_silence_ns
// without one, or a change of form. Sequences are the frame numbers (continued across a wrap-around), or
// else count the session's frames from 1. No capture time is sent: poses carry none.
// Bounds. At most max_senders sockets are reassembled and max_avatars avatars followed at once; one
// silent for sender_timeout_ns makes room for a newcomer (kSourceSenders otherwise).
//
// Frame path: Decode reads in place (a split frame in the sender's fixed buffer) and allocates nothing
// once an avatar has been seen.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "math/euler.h"
#include "protocols/axis/assembler.h"
#include "protocols/axis/frame.h"
#include "protocols/ingress.h"
#include "protocols/source_slots.h"

namespace animera::axis {

// The rotation order of Axis Neuron's BVH exports and what readers of its broadcast ask it for, "YXZ":
// L = Ry Rx Rz.
inline constexpr EulerOrder kDefaultRotation{{1, 0, 2}};
// The listener's port unless told another: the UDP port third-party readers of the broadcast use (Axis
// Neuron sends where its Broadcasting settings say; Noitom's SDK samples connect by TCP to 7001).
inline constexpr uint16_t kDefaultPort = 7002;

struct DecoderOptions {
  std::shared_ptr<const Skeleton> skeleton;         // the performer's; null: the built-in "axis" (CheckSkeleton)
  EulerOrder rotation = kDefaultRotation;           // Axis Neuron's "Rotation" output setting
  size_t max_senders = 16;                          // sockets whose frames are joined at once
  size_t max_avatars = 32;                          // avatars followed at once
  uint64_t sender_timeout_ns = 10'000'000'000ull;   // a socket or avatar silent this long makes room
  uint64_t restart_silence_ns = 1'000'000'000ull;   // forms without frame numbers: a longer silence is a restart
  uint64_t announce_interval_ns = 1'000'000'000ull; // the skeleton announced again this often
};

// Whether `skeleton` (read from `file`) can be an Axis stream's: Axis Neuron's 59 bones by name, in
// broadcast order, under the same parents, without rest rotations, in BVH axes. The error names the
// file and the first joint that differs.
Status CheckSkeleton(const Skeleton& skeleton, const std::string& file);

class Decoder final : public IngressDecoder, private FrameAssembler::Consumer {
 public:
  explicit Decoder(DecoderOptions options = {});
  void Decode(Datagram& datagram, IngressSink& sink) override;
  // One line per avatar: its stream, host, index, frames and form.
  std::string Summary() const override;

 private:
  struct Sender {
    FrameAssembler assembler;
  };
  // An avatar: its host, index and name as sent.
  struct AvatarKey {
    net::Endpoint host;
    uint32_t index = 0;
    uint8_t name_size = 0;
    std::array<char, kMaxNameBytes> name{};
    friend bool operator==(const AvatarKey&, const AvatarKey&) = default;
  };
  struct Avatar {
    std::string stream;
    uint16_t port = 0;             // the source port of its frames: another is Axis Neuron started again
    Form form = Form::kText;
    ChannelLayout layout;
    uint64_t announced_session = 0;  // the session the skeleton was last announced with
    uint64_t next_announce_ns = 0;
    uint64_t last_frame_ns = 0;
    uint32_t last_index = 0;       // numbered forms: the last frame number
    uint64_t epoch = 0;            // numbered forms: wrap-arounds of the frame number this session
    uint64_t sequence = 0;         // the last sequence sent
    uint64_t frames = 0;
    std::vector<Quat> rotations;   // the frame being decoded
  };
  using Senders = SourceSlots<net::Endpoint, Sender>;
  using Avatars = SourceSlots<AvatarKey, Avatar>;

  void OnBinaryFrame(std::span<const uint8_t> frame) override;
  void OnTextFrame(std::string_view frame) override;
  void OnDrop(DropReason reason) override;
  void OnFrame(const Frame& frame);
  void Announce(Avatars::Slot& slot);

  DecoderOptions options_;
  const Skeleton* skeleton_;
  uint64_t fingerprint_;
  Senders senders_;
  Avatars avatars_;
  std::array<float, kMaxValues> values_{};  // the frame's floats
  std::vector<Quat> scratch_;                // its pose, before it is an avatar's
  // The datagram being decoded and where it reports.
  Datagram* datagram_ = nullptr;
  IngressSink* sink_ = nullptr;
};

}  // namespace animera::axis
