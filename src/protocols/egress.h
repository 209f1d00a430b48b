// SPDX-License-Identifier: MIT
//
// The egress seam: an encoder per output format turns the kernel's output for one retarget into the
// datagrams of one frame. One encoder serves one output, and one output serves every subscription and
// destination that asked for the same stream, character, map, options and format: its frame is computed
// and encoded once, and the same bytes go to each address. To add a format, see docs/architecture.md:
// an encoder in its protocol's folder and one row in protocols/registry/output_formats.cc.
//
// An encoder owns `slots()` frame slots, used in turn by the engine, so frames waiting to be sent keep
// their bytes: the kernel writes rotations straight into Rotations(slot) (which may lie inside the
// datagram itself, as in the native format), then Encode writes everything else. Encoders are built off
// the frame path (on the retarget build thread); Rotations, Encode and StampSendTime allocate nothing,
// throw nothing and never block.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "base/result.h"
#include "kernel/retarget_table.h"
#include "math/quat.h"
#include "rig/skeleton.h"
#include "timing/timecode.h"

namespace animera {

// What the source frame said about itself, carried into the output.
struct FrameStamps {
  uint64_t sequence = 0;
  uint64_t session = 0;
  uint64_t capture_time_ns = 0;          // source clock; 0: unknown
  uint64_t source_send_time_ns = 0;      // source clock; 0: unknown
  uint64_t server_receive_time_ns = 0;   // server clock
  // The instant the pose is (timing/delivery.h), on the source's clock and on the server's: the capture
  // time and the receive time for a frame sent as it came; 0: the same as those.
  uint64_t pose_time_ns = 0;
  uint64_t pose_server_time_ns = 0;
  // The SMPTE timecode of the instant the frame shows (docs/timing.md, Timecode); only when the
  // output's EncoderSetup::timecode is on.
  std::optional<timing::Timecode> timecode = std::nullopt;
};

// Everything an encoder is built from.
struct EncoderSetup {
  std::string stream;
  const Skeleton* target = nullptr;       // the character, in its own axis convention
  const RetargetTable* table = nullptr;   // joint counts and the root-motion joint
  uint32_t generation = 0;                // changes whenever the output is rebuilt
  size_t slots = 1;
  uint64_t time_origin_ns = 0;            // the server's start (for formats that send relative time)
  bool timecode = false;                  // frames carry a timecode (a format lays out room for it)
};

class EgressEncoder {
 public:
  virtual ~EgressEncoder() = default;
  virtual size_t slots() const = 0;
  // Where the kernel writes the frame's target rotations (target joint order, 16-byte aligned). The same
  // span for the encoder's whole life, as is each slot's Datagrams(): the engine reads both once.
  virtual std::span<Quat> Rotations(size_t slot) = 0;
  // Completes the slot's datagrams from the rotations written and the root joint's translation (in the
  // character's units; ignored when the table moves no joint).
  virtual void Encode(size_t slot, const FrameStamps& stamps, Vec3 root_translation) = 0;
  // The slot's datagrams, in sending order; their bytes are what the last Encode of the slot wrote.
  virtual std::span<const std::span<const uint8_t>> Datagrams(size_t slot) const = 0;
  // Just before the send call: formats that carry their send time write it.
  virtual void StampSendTime(size_t, uint64_t) {}
  // What a receiver that never subscribed (a multicast group's) needs to read the frames, sent to such
  // receivers beside them every few hundred milliseconds; built with the encoder. Empty: the format
  // needs none (VMC names every bone in every frame).
  virtual std::span<const uint8_t> Description() const { return {}; }
};

// Where a destination of a format with a transport of its own (DDS) goes: the format's row opens a sink
// for it, and the shell hands the sink each frame's datagrams instead of sending them to an address.
struct SinkSetup {
  std::string topic;      // the DDS topic
  std::string character;  // the destination's character, with the stream the key of its samples
  bool reliable = false;  // reliable delivery; else best effort (the default)
  uint32_t history = 1;   // samples kept per instance
  uint32_t domain = 0;    // the DDS domain

  friend bool operator==(const SinkSetup&, const SinkSetup&) = default;
};

class FrameSink {
 public:
  virtual ~FrameSink() = default;
  // Frame path: copies the datagram for the sink's own thread, or refuses it (false: counted as not
  // sent); allocates nothing, throws nothing and never blocks.
  virtual bool Offer(std::span<const uint8_t> datagram) = 0;
  // The sink's own counts, for the server's summary ("" when nothing to say).
  virtual std::string Summary() const = 0;
};

// One output format: a row of the registry (protocols/registry/output_formats.h). Rows are long-lived
// (static), so outputs, destinations and subscriptions refer to them by pointer.
struct OutputFormat {
  std::string_view name;         // `format NAME` in a destination
  std::string_view description;  // one line, for help and errors
  bool keyed = false;            // a shared key (protocols/shared_key.h) tags its datagrams
  Result<std::unique_ptr<EgressEncoder>> (*make)(const EncoderSetup& setup) = nullptr;
  // For receivers that take it without subscribing: `serve --FLAG HOST[:PORT]` sends every frame there
  // (the receivers' usual port when none is given) retargeted onto `character`; empty: no flag.
  std::string_view flag;
  uint16_t default_port = 0;
  std::string_view character;
  // Set for a format with a transport of its own: a sink per destination, opened off the frame path.
  Result<std::unique_ptr<FrameSink>> (*open_sink)(const SinkSetup& setup) = nullptr;
};

}  // namespace animera
