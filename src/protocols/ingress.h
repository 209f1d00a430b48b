// SPDX-License-Identifier: MIT
//
// The ingress seam: a decoder per protocol turns datagrams into skeleton announcements, source poses and
// control requests, or a counted drop, and hands each to the engine through an IngressSink. The engine
// knows nothing else of any protocol. To add a protocol, see docs/architecture.md.
//
// Frame path: Decode and OnPose allocate nothing, throw nothing and never block. A pose's rotations
// point into the datagram or into the decoder's own storage and stay valid until the decoder's next
// EndBatch; the engine checks and renormalises them in place (CheckRotations).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "base/result.h"
#include "math/quat.h"
#include "protocols/control.h"
#include "protocols/datagram.h"
#include "protocols/drop_reason.h"
#include "protocols/egress.h"
#include "rig/skeleton.h"
#include "timing/timecode.h"

namespace animera {

// One frame of a source stream, in the stream's skeleton joint order. Times are nanoseconds; the
// capture and send times are on the source's clock (0: the protocol carries none), the receive time on
// the server's CLOCK_MONOTONIC.
struct SourcePose {
  std::string_view stream;
  uint64_t session = 0;   // a new value means the sender restarted (protocols/sequence.h)
  uint64_t sequence = 0;  // increases by one per frame within a session
  uint64_t capture_time_ns = 0;
  uint64_t send_time_ns = 0;
  uint64_t receive_ns = 0;
  std::span<Quat> rotations;  // local to the parent
  Vec3 root_position{0.0f};   // the root joint's local translation
  // The source's own timecode of the frame, where its protocol carries one (docs/timing.md, Timecode).
  timing::SourceTimecode timecode;
  // Completed only when the next frame began (a VMC frame that lacked bones), so the next one usually
  // comes in the same receive batch: the engine sends this one at once instead of letting it be superseded.
  bool late = false;
};

// A stream's skeleton. Reading it is deferred: senders repeat announcements, and an unchanged one
// (same fingerprint) is skipped without reading or allocating.
struct SkeletonAnnouncement {
  std::string_view stream;
  uint64_t session = 0;
  uint64_t fingerprint = 0;  // equal for equal announcements
  Result<Skeleton> (*read)(const void* context, const std::string& where) = nullptr;
  const void* context = nullptr;  // valid during the OnSkeleton call only

  // `where` names the sender in messages.
  Result<Skeleton> Read(const std::string& where) const { return read(context, where); }
};

// A client's request on a control port. The whole subscription is read only when needed, so a
// heartbeat costs no allocation.
struct ControlRequest {
  enum class Kind : uint8_t { kSubscribe, kHeartbeat, kUnsubscribe, kStats };
  Kind kind = Kind::kSubscribe;
  std::string_view stream;  // kStats: empty
  uint64_t request_id = 0;
  std::span<const uint8_t> token;           // the address token the client echoes; empty: none
  const ControlEncoder* replies = nullptr;  // how to answer (long-lived)
  const OutputFormat* frames = nullptr;     // kSubscribe: the format the subscriber's frames go out in
  Result<SubscriptionRequest> (*read)(const void* context, const std::string& where) = nullptr;
  const void* context = nullptr;  // valid during the OnControl call only

  // kSubscribe only: the whole request; errors (an inline skeleton that does not validate) name `where`.
  Result<SubscriptionRequest> ReadSubscription(const std::string& where) const { return read(context, where); }
};

// What a decoder reports to. Every datagram ends in exactly one of: a pose, an announcement, a control
// request, one or more drops, or (for protocols that assemble frames from several datagrams) nothing
// yet. A protocol message that is ignored (VMC's unknown addresses) is counted as a drop too. A datagram
// that carries several actors (NatNet's frames and model definitions) gives a pose, an announcement or
// a drop per actor; one the decoder uses for itself (NatNet's server info) gives nothing.
class IngressSink {
 public:
  virtual void OnPose(SourcePose& pose, const Datagram& from) = 0;
  virtual void OnSkeleton(const SkeletonAnnouncement& announcement, const Datagram& from) = 0;
  virtual void OnControl(const ControlRequest& request, const Datagram& from) = 0;
  virtual void OnDrop(DropReason reason) = 0;

 protected:
  ~IngressSink() = default;
};

// A datagram a decoder asks the shell to send from the decoder's own socket: a request to the software
// that streams to it (a NatNet client's connect, its requests for definitions, its keep-alives), so the
// replies come back to that socket. Its bytes are the decoder's and stay valid until its next call.
struct OutgoingDatagram {
  std::span<const uint8_t> bytes;
  net::Endpoint to;
};
// The most a decoder is asked for at once.
inline constexpr size_t kMaxOutgoing = 8;

class IngressDecoder {
 public:
  virtual ~IngressDecoder() = default;
  virtual void Decode(Datagram& datagram, IngressSink& sink) = 0;
  // After the last datagram of a receive batch, once the engine has used every pose of the batch.
  virtual void EndBatch(IngressSink&) {}
  // Who sends to this socket: sources (frames, announcements) or subscribers (control). The engine
  // applies the matching allowlist.
  virtual bool serves_subscribers() const { return false; }
  // What the server prints about this socket's senders at exit (lines ending in '\n'), beyond the
  // engine's own counts: what the protocol tells of its senders that frames do not carry. Off the frame path.
  virtual std::string Summary() const { return {}; }
  // What to send from this socket now (`now_ns`: CLOCK_MONOTONIC): the shell asks after every receive
  // batch and at every tick of its timer (50 ms), with room for kMaxOutgoing, and sends each of the
  // first N (the return value) once, untagged and without waiting: one the socket refuses is lost, and
  // a decoder that needs it sends it again on its own schedule. Frame path: allocates nothing.
  virtual size_t Outgoing(uint64_t now_ns, std::span<OutgoingDatagram> out) {
    (void)now_ns, (void)out;
    return 0;
  }
};

// Checks rotations and renormalises, in place, any within kNormTolerance of unit length. Returns
// kNonFinite, kNotNormalized or kNone. Allocation-free; the engine runs it on every pose.
inline constexpr float kNormTolerance = 1e-3f;

// The longest stream name the engine takes, in bytes: names are shown, logged and listed in Stats.
inline constexpr size_t kMaxStreamName = 256;
DropReason CheckRotations(std::span<Quat> rotations);

}  // namespace animera
