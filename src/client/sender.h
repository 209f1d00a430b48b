// SPDX-License-Identifier: MIT
//
// A live source: announces its skeleton and streams SourceFrames to the server's ingress port
// (native::kDefaultIngressPort). One Sender is one stream of one run (session); it is not thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include <flatbuffers/flatbuffers.h>

#include "base/result.h"
#include "client/transport.h"
#include "math/quat.h"
#include "net/endpoint.h"
#include "rig/skeleton.h"
#include "timing/timecode.h"

namespace animera::client {

struct SenderOptions {
  // The run's identifier, carried by every message; a new value tells the server the source restarted.
  // Absent: 64 random bits from std::random_device.
  std::optional<uint64_t> session;
  // Set: the UdpTransport Open makes tags every datagram (a transport passed in is used as it is).
  std::optional<SharedKey> key = std::nullopt;
};

class Sender {
 public:
  // `transport` absent: a connected UdpTransport to `server` (its ingress port). Fails for an empty
  // stream name or when the socket cannot be opened.
  static Result<Sender> Open(const net::Endpoint& server, std::string stream, const SenderOptions& options = {},
                             std::unique_ptr<Transport> transport = nullptr);

  Sender(Sender&&) noexcept;
  Sender& operator=(Sender&&) noexcept;
  ~Sender();

  // Sends a SkeletonAnnouncement. Send it before the first frame and again whenever the server may have
  // missed it (periodically, since announcements travel over UDP too). Later frames must carry one
  // rotation per joint of the last announced skeleton. Fails when the announcement does not fit in one
  // datagram (kMaxDatagram) or the transport fails.
  Status Announce(const Skeleton& skeleton);

  // Builds a SourceFrame (sequence one more than the last, send_time_ns = CLOCK_MONOTONIC now) in a
  // reused builder, so nothing is allocated per frame once the builder has grown to the frame size, and
  // sends it. `rotations` are local to the parent in the announced joint order; `capture_time_ns` is the
  // capture instant on this host's CLOCK_MONOTONIC. The sequence advances even when the transport fails,
  // since the server must see the loss as a gap. Fails (before building) for more than
  // kMaxJoints rotations or a count that differs from the announced skeleton's joints. Once the
  // builder has grown, allocates nothing, failures included (the status names no stream: the caller
  // knows which sender it asked).
  // `timecode`: the source's own SMPTE timecode of the frame, if it has one (a rate of 0: it counts at
  // the server's; docs/timing.md, Timecode).
  SendStatus SendFrame(std::span<const Quat> rotations, Vec3 root_position, uint64_t capture_time_ns,
                       const std::optional<timing::Timecode>& timecode = std::nullopt);

  uint64_t sequence() const { return sequence_; }  // of the last frame built; 0 before the first
  uint64_t session() const { return session_; }
  const std::string& stream() const { return stream_; }
  const net::Endpoint& server() const { return server_; }

  // Replaces the link (e.g. with a LossyTransport around a UdpTransport); the sequence continues.
  void SetTransport(std::unique_ptr<Transport> transport);
  Transport& transport() { return *transport_; }

 private:
  Sender(net::Endpoint server, std::string stream, uint64_t session, std::unique_ptr<Transport> transport);

  net::Endpoint server_;
  std::string stream_;
  uint64_t session_ = 0;
  uint64_t sequence_ = 0;
  std::optional<size_t> announced_joints_;
  std::unique_ptr<Transport> transport_;
  flatbuffers::FlatBufferBuilder builder_;
};

}  // namespace animera::client
