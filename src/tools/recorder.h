// SPDX-License-Identifier: MIT
//
// The recorder behind `animera record`: every datagram a socket receives goes into a recording file
// (tools/recording.h) exactly as it arrived, with its arrival time on CLOCK_MONOTONIC: the kernel's own
// receive stamp of that datagram (net::ArrivalMonotonicNs), so datagrams read in one batch keep theirs.
//
// Two modes:
//   - listen: binds an address and records whatever arrives there, from anyone (in place of a server,
//     or on a port a source is pointed at); a multicast group's address is joined (on `interface`, or
//     every interface that is up), so a server's multicast destination is recorded without subscribing;
//   - subscribe: subscribes to a server's subscriber port from its own socket, connected to the server
//     so only the server's datagrams arrive, and records them all: the SubscriptionAcks (they carry the
//     target joint order dump needs), then the TargetFrames. The conversation is a client
//     SubscriptionSession (client/session.h), as client::Subscriber's: it resends the Subscribe until
//     answered, answers the server's Challenge, heartbeats at the interval the ack asks for, subscribes
//     again when the server has forgotten it (an Error ack to a heartbeat: the server restarted) or
//     went silent, and unsubscribes at the end.
//
// The report counts what it recorded by looking at each datagram, never changing it: FlatBuffers
// messages by their identifier, OSC (VMC) datagrams by validating them (osc::Validate) and counting
// their /VMC/Ext/Blend/Apply messages, each of which ends a VMC frame.
//
// The receive loop allocates nothing per datagram and never waits longer than 100 ms at a time, so the
// stop flag, the duration and the writer's flush interval are all kept.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "base/result.h"
#include "net/endpoint.h"
#include "net/udp_socket.h"
#include "tools/recording.h"
#include "protocols/native/messages.h"
#include "protocols/shared_key/shared_key.h"

namespace animera::tools {

struct RecordOptions {
  std::string path;
  // What is recorded, for the file's header; empty: made from the mode ("listen 127.0.0.1:47800",
  // "subscribe 127.0.0.1:47801 stream mocap").
  std::string description;
  std::optional<net::Endpoint> listen;  // listen mode, or
  std::string interface;                // listen mode on a multicast group: the interface to join it on
  net::Endpoint server;                 // subscribe mode: the server's subscriber address
  SubscriptionRequest subscription;  // subscribe mode: the stream, target, map, options
  double duration_seconds = 0;          // > 0: stop after this long
  std::chrono::milliseconds ack_timeout{2000};  // for the first answer to the Subscribe
  int subscribe_attempts = 4;           // Subscribes sent, spread over ack_timeout, until answered
  size_t receive_batch = 64;            // datagrams per recvmmsg
  net::SocketOptions socket{.receive_buffer_bytes = 4 << 20};
  RecordingWriterOptions writer;
  // The shared key of the traffic recorded: what the recorder sends is tagged, and what arrives is
  // recorded without its tag, or counted as unauthenticated and not recorded.
  std::optional<SharedKey> key = std::nullopt;
  // Subscribe mode: if set, told each time the server acknowledges the subscription (again, after it
  // restarted): "record: subscribed (live)" or "(pending: the stream has not started)". A script
  // starts its source after this line.
  std::FILE* progress = nullptr;
};

struct RecordReport {
  uint64_t records = 0;          // records in the file
  uint64_t bytes = 0;            // the file's size
  uint64_t datagrams = 0;        // received (records plus the ones not recorded)
  uint64_t frames = 0;           // SourceFrames and TargetFrames among the records (by identifier)
  uint64_t acks = 0;             // SubscriptionAcks among the records
  uint64_t osc = 0;              // valid OSC datagrams among the records (a VMC sender's bundles)
  uint64_t vmc_frames = 0;       // /VMC/Ext/Blend/Apply messages in them: VMC frames
  uint64_t too_large = 0;        // datagrams over kMaxPayload (or cut by the kernel): not recorded
  uint64_t unauthenticated = 0;  // with a key: datagrams without a good tag, not recorded
  uint64_t receive_errors = 0;   // receive calls that failed (ECONNREFUSED while the server is down)
  uint64_t subscribes = 0, heartbeats = 0, send_failures = 0;
  uint64_t duration_ns = 0;
  bool stopped = false;          // by the stop flag (not the duration)
  std::string failure;           // empty: a clean end; else why recording stopped early
  // "recorded 1234 records (567 KB) in 12.3 s: 1200 frames, 2 acks"; with OSC "...: 40 OSC datagrams,
  // 10 VMC frames (Blend/Apply)", the native counts then only when there are some.
  std::string Format() const;
};

class Recorder {
 public:
  // Creates the file (header written) and the socket; in subscribe mode nothing is sent yet. Fails
  // for a file or socket that cannot be set up, a subscription without a stream, or one that does not
  // fit in a datagram.
  static Result<Recorder> Open(RecordOptions options);

  Recorder(Recorder&&) noexcept;
  Recorder& operator=(Recorder&&) noexcept;
  ~Recorder();

  // The bound address (listen mode: the real port after binding port 0).
  net::Endpoint local_endpoint() const;

  // Records until *stop, the duration, or a failure: the file cannot be written, or in subscribe mode
  // the server refuses the subscription or does not answer within ack_timeout. The file is flushed,
  // fsynced and closed either way, and the report says what it holds. Call once.
  RecordReport Run(const std::atomic<bool>* stop = nullptr);

 private:
  struct State;
  explicit Recorder(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace animera::tools
