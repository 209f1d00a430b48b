// SPDX-License-Identifier: MIT
//
// The client side of a subscription, for engines and tools: subscribes to one stream on the server's
// subscriber port (native::kDefaultSubscriberPort), then a background thread receives the TargetFrames,
// keeps the newest, and sends the heartbeats that keep the subscription alive. The conversation is a
// SubscriptionSession (client/session.h): challenges answered, and a subscription the server forgot (it
// restarted) or that went silent subscribed again. Or, instead of subscribing, it joins the multicast
// group a server's destination sends to (Join) and reads the same frames there, described in-band.
//
// Threads: Latest() may be called from any number of threads at once and takes no lock: the receive
// thread publishes each kept frame into preallocated storage under a sequence lock (base/seqlock.h:
// std::atomic only), and a reader copies it out, retrying in the rare case the writer was mid-frame.
// The receive thread allocates nothing per frame. The other members may be called from any thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "base/result.h"
#include "math/quat.h"
#include "net/endpoint.h"
#include "net/udp_socket.h"
#include "protocols/drop_reason.h"
#include "protocols/native/messages.h"
#include "protocols/shared_key/shared_key.h"
#include "timing/timecode.h"

namespace animera::client {

// One retargeted frame, copied out of the subscriber. Times are nanoseconds: the capture and source
// send times are on the source host's CLOCK_MONOTONIC, the server times on the server's, and
// client_receive_time_ns on this host's (taken right after the receive system call returned).
struct TargetFrame {
  std::string stream;
  uint64_t sequence = 0;  // the source frame's sequence
  uint64_t capture_time_ns = 0;
  uint64_t source_send_time_ns = 0;
  uint64_t server_receive_time_ns = 0;
  uint64_t server_send_time_ns = 0;
  uint64_t client_receive_time_ns = 0;
  // Local to the parent, in the subscriber's skeleton order (SubscriptionAck::target_joints). Resized
  // to the frame's joint count: reserve it once and copying a frame never allocates.
  std::vector<Quat> rotations;
  Vec3 root_position{0.0f};  // local translation of joint `root_joint`
  int32_t root_joint = -1;   // -1: the server drives no root motion
  uint32_t retarget_generation = 0;
  uint64_t source_session = 0;  // the source's run: a change means the source restarted
  // The instant of the source's capture clock this pose is (timing/delivery.h): the capture time for a
  // frame sent as it came, between or past capture times for a clock or predict delivery.
  uint64_t pose_time_ns = 0;
  // The SMPTE timecode of the instant the frame shows, from a server with a `timecode` setting
  // (docs/timing.md, Timecode); none otherwise.
  std::optional<timing::Timecode> timecode;
};

struct SubscriberOptions {
  // How long Subscribe waits for an Ok acknowledgement. The Subscription is sent up to `send_attempts`
  // times, evenly spread over the timeout, until the server answers at all.
  std::chrono::milliseconds ack_timeout{2000};
  int send_attempts = 4;
  // 0: the ack's heartbeat_interval_ms, or 1 s when it gives none.
  std::chrono::milliseconds heartbeat_interval{0};
  // Nothing from the server for this long (no frame, no ack) while subscribed: subscribe again.
  std::chrono::milliseconds silence{10'000};
  net::SocketOptions socket{.receive_buffer_bytes = 1 << 20};
  // The server's shared key, when it has one: what is sent is tagged, and what arrives without a good
  // tag is dropped (kUnauthenticated).
  std::optional<SharedKey> key = std::nullopt;
  // Join only: the interface to join the group on ("eth1"); empty: every interface that is up.
  std::string interface;
};

struct SubscriberCounters {
  uint64_t datagrams = 0;        // everything the socket delivered
  uint64_t frames = 0;           // TargetFrames kept as the newest (each one Latest() could return)
  uint64_t acks = 0;             // SubscriptionAcks for this subscription, repeats included
  uint64_t descriptions = 0;     // Join: the group's OutputDescriptions of the stream, repeats included
  uint64_t stats = 0;            // Stats replies
  uint64_t challenges = 0;       // Challenges taken: a token the server issued, first or renewed
  uint64_t heartbeats_sent = 0;
  uint64_t send_failures = 0;    // heartbeats, subscriptions and stats requests the socket refused
  uint64_t receive_errors = 0;   // receive calls that failed with an errno
  // Datagrams dropped, by reason: kTooLarge (truncated), the Inspect reasons, kWrongPort (a valid
  // message a client does not take), kUnknownStream (a frame of another stream), kUnknownSubscription
  // (an ack for another request), kJointCountMismatch (more than kMaxJoints rotations), kStale
  // (older than the newest frame), kDuplicate (the newest frame again), and for Join kUndescribed (a
  // frame of a generation no description has named yet).
  DropCounts drops{};
};

class Subscriber {
 public:
  // Frame ordering: a frame is kept when it is newer than the newest kept one. A higher retarget_generation
  // starts a new order and a lower one is stale; within a generation, (source_session, sequence)
  // follow the protocol's rules (SequenceTracker): a new session is a source restart, an equal
  // sequence a duplicate unless its pose_time_ns is later (a clock delivery's next tick), a lower one
  // stale.

  // Binds an ephemeral UDP port of the server's family, sends `request` (action forced to Subscribe;
  // request_id 0 is replaced by a random one) and waits for the server's acknowledgement (a Challenge
  // on the way is answered at once):
  //   - Ok: returns, with the ack readable through ack(), and starts the receive thread;
  //   - Error: fails with the server's message;
  //   - Pending (the stream has not announced its skeleton): keeps waiting, sending heartbeats, for the
  //     Ok that follows; fails at the timeout saying the subscription is still pending, with the
  //     server's message.
  // No answer within the timeout fails naming the server and the time waited. Frames arriving before
  // the Ok ack are kept.
  static Result<Subscriber> Subscribe(const net::Endpoint& server, SubscriptionRequest request,
                                      const SubscriberOptions& options = {});

  // Joins the multicast group a server's destination sends to (`group`: its address and port) instead
  // of subscribing: nothing is ever sent. The socket is bound to the group's address and port (shared
  // with other receivers on this host), so only the group's datagrams arrive. A frame is kept once the
  // group's OutputDescription (the server sends one about every 250 ms) has named its stream and
  // retarget generation; ack() then holds the description as an Ok acknowledgement would (the stream,
  // the target joints in frame order, their count). Waits up to options.ack_timeout for the first
  // description and fails naming the group when none came. With options.key, only datagrams with a
  // good tag are read.
  static Result<Subscriber> Join(const net::Endpoint& group, std::string stream, const SubscriberOptions& options = {});

  Subscriber(Subscriber&&) noexcept;
  Subscriber& operator=(Subscriber&&) noexcept;
  // Stops the receive thread, then sends an Unsubscribe (a Subscriber that joined a group leaves it).
  ~Subscriber();

  // Copies the newest frame into `out`; false (and `out` untouched) before the first frame. Lock-free
  // and, once out.rotations has the capacity, allocation-free (out.stream is assigned only when it
  // differs).
  bool Latest(TargetFrame& out) const;

  // The frames kept so far (each one Latest() returned or could have), and the `index`-th of them
  // (from 0) while it is among the last kRecentFrames: false for one not kept yet or already
  // overwritten. Lock-free and allocation-free like Latest(). A Sampler (client/sampler.h) reads these.
  static constexpr size_t kRecentFrames = 8;
  uint64_t kept_frames() const;
  bool Recent(uint64_t index, TargetFrame& out) const;

  // Blocks until the newest frame's sequence is greater than `after_sequence` and copies it into
  // `out`; false at the timeout (`out` may then hold an older frame). Pass 0 for any frame (and after a
  // source restart, whose sequence starts again).
  bool WaitForFrame(uint64_t after_sequence, std::chrono::nanoseconds timeout, TargetFrame& out) const;

  // Sends a StatsRequest from this subscription's socket and waits for the matching Stats reply,
  // resending up to three times within the timeout. Fails at the timeout naming the server, and at once
  // for a Subscriber that joined a group (no server to ask).
  Result<StatsInfo> RequestStats(std::chrono::milliseconds timeout = std::chrono::milliseconds(1000));

  // The newest acknowledgement for this subscription: the Ok that Subscribe returned with, or a later
  // one (the server acknowledges again when it rebuilds the retarget).
  AckInfo ack() const;
  SubscriberCounters counters() const;

  const net::Endpoint& server() const;
  net::Endpoint local_endpoint() const;
  const std::string& stream() const;
  uint64_t request_id() const;
  std::chrono::milliseconds heartbeat_interval() const;

 private:
  struct Core;
  explicit Subscriber(std::unique_ptr<Core> core);
  std::unique_ptr<Core> core_;
};

}  // namespace animera::client
