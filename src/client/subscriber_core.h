// SPDX-License-Identifier: MIT
//
// What a client::Subscriber's receive side is: its socket, its conversation with the server (or, when
// it joined a group, the group's description), the frames it keeps and the replies it waits for, and
// the handling of each datagram. Private to client/subscriber.cc, which drives it from the caller's
// thread until subscribed (or described) and then from its receive thread.
#pragma once

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <climits>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "client/frame_store.h"
#include "client/session.h"
#include "client/subscriber.h"
#include "protocols/native/output_description.h"
#include "protocols/sequence.h"

namespace animera::client {

// Frames are at most 16 KiB (kMaxJoints rotations); the slots are sized for any datagram so a large
// ack or stats reply is never cut.
inline constexpr size_t kReceiveSlots = 8;
inline constexpr int kStatsSends = 3;
inline constexpr size_t kStatsRepliesKept = 8;

inline std::string Ms(std::chrono::milliseconds d) { return std::to_string(d.count()) + " ms"; }

struct Subscriber::Core {
  net::Endpoint server;
  std::string stream;
  std::string where;  // "subscription to stream 'x' at host:port", for messages
  uint64_t request_id = 0;
  net::UdpSocket socket;
  std::optional<SharedKey> key;
  net::ReceiveBatch batch{kReceiveSlots, net::ReceiveBatch::kDefaultSlotCapacity};
  int wake_fd = -1;  // an eventfd: the destructor's wake-up for the receive thread
  // Touched only by whoever receives: Subscribe's caller, then the receive thread (and the destructor
  // after it stopped).
  std::optional<SubscriptionSession> session;  // none for a Subscriber that joined a group
  bool joined = false;
  std::optional<uint32_t> described_generation;  // joined: the generation of the newest description
  std::atomic<int64_t> heartbeat_interval_ms{1000};
  std::thread thread;
  std::atomic<bool> stop{false};

  FrameStore store;
  // The last kRecentFrames frames kept, frame k in recent[k % kRecentFrames], for Samplers; `kept`
  // counts them and is stored after the frame is.
  std::array<FrameStore, Subscriber::kRecentFrames> recent;
  std::atomic<uint64_t> kept{0};
  // Ordering state, touched only by whoever receives: Subscribe's caller, then the receive thread.
  bool have_frame = false;
  uint32_t generation = 0;
  uint64_t last_pose_time = 0;  // of the newest kept frame
  SequenceTracker order;  // within the current retarget generation

  std::atomic<int> waiters{0};
  std::mutex wait_mutex;
  std::condition_variable wait_cv;

  mutable std::mutex ack_mutex;
  std::optional<AckInfo> latest_ack;

  std::mutex stats_mutex;
  std::condition_variable stats_cv;
  std::vector<StatsInfo> stats_replies;
  std::vector<uint8_t> stats_token;  // the session's token, for stats requests from other threads
  std::atomic<uint64_t> stats_token_changes{0};
  std::atomic<uint64_t> next_stats_id{1};

  std::atomic<uint64_t> datagrams{0}, frames{0}, acks{0}, descriptions{0}, stats{0}, challenges{0}, heartbeats_sent{0},
      send_failures{0}, receive_errors{0};
  std::array<std::atomic<uint64_t>, static_cast<size_t>(DropReason::kCount)> drops{};

  ~Core() {
    Stop();
    if (wake_fd >= 0) ::close(wake_fd);
  }

  void Drop(DropReason reason) { drops[static_cast<size_t>(reason)].fetch_add(1, std::memory_order_relaxed); }

  bool SendControl(std::span<const uint8_t> bytes) {
    SharedKey::Tag tag;
    std::span<const uint8_t> trailer;
    if (key) tag = key->TagOf(bytes), trailer = tag;
    if (socket.SendTo(bytes, server, trailer) < 0) {
      send_failures.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    return true;
  }

  std::optional<AckInfo> LatestAck() const {
    std::lock_guard lock(ack_mutex);
    return latest_ack;
  }

  // Receives until the socket is empty.
  void Drain() {
    for (;;) {
      const int n = socket.Receive(batch);
      if (n < 0) receive_errors.fetch_add(1, std::memory_order_relaxed);
      if (n <= 0) return;
      for (const net::ReceivedDatagram& d : batch.datagrams()) Handle(d);
      if (static_cast<size_t>(n) < batch.capacity()) return;
    }
  }

  void Handle(const net::ReceivedDatagram& d) {
    datagrams.fetch_add(1, std::memory_order_relaxed);
    if (d.truncated) return Drop(DropReason::kTooLarge);
    std::span<const uint8_t> bytes = d.bytes;
    if (key) {
      const std::optional<std::span<const uint8_t>> body = key->Verify(bytes);
      if (!body) return Drop(DropReason::kUnauthenticated);
      bytes = *body;
    }
    const native::Inspection inspection = native::Inspect(bytes);
    if (inspection.drop != DropReason::kNone) return Drop(inspection.drop);
    if (joined) {
      // A group carries frames and their descriptions, nothing else a receiver takes.
      if (inspection.kind == native::MessageKind::kOutputDescription) {
        return HandleDescription(*flatbuffers::GetRoot<fb::OutputDescription>(bytes.data()));
      }
      if (inspection.kind != native::MessageKind::kTargetFrame) return Drop(DropReason::kWrongPort);
      const auto& frame = *flatbuffers::GetRoot<fb::TargetFrame>(bytes.data());
      if (!described_generation || frame.retarget_generation() != *described_generation) return Drop(DropReason::kUndescribed);
      return HandleFrame(frame, d.receive_time_ns);
    }
    switch (inspection.kind) {
      case native::MessageKind::kTargetFrame:
        session->OnHeard(d.receive_time_ns);
        return HandleFrame(*flatbuffers::GetRoot<fb::TargetFrame>(bytes.data()), d.receive_time_ns);
      case native::MessageKind::kSubscriptionAck:
        return HandleAck(*flatbuffers::GetRoot<fb::SubscriptionAck>(bytes.data()), d.receive_time_ns);
      case native::MessageKind::kStats:
        session->OnHeard(d.receive_time_ns);
        return HandleStats(*flatbuffers::GetRoot<fb::Stats>(bytes.data()));
      case native::MessageKind::kChallenge:
        return HandleChallenge(*flatbuffers::GetRoot<fb::Challenge>(bytes.data()), d.receive_time_ns);
      default:
        return Drop(DropReason::kWrongPort);
    }
  }

  void HandleFrame(const fb::TargetFrame& frame, uint64_t receive_ns) {
    if (frame.stream() != nullptr && frame.stream()->string_view() != stream) return Drop(DropReason::kUnknownStream);
    const auto* rotations = frame.rotations();
    const size_t count = rotations != nullptr ? rotations->size() : 0;
    if (count > kMaxJoints) return Drop(DropReason::kJointCountMismatch);
    const uint64_t sequence = frame.sequence();
    const uint32_t retarget_generation = frame.retarget_generation();
    const uint64_t source_session = frame.source_session();
    if (have_frame && retarget_generation < generation) return Drop(DropReason::kStale);
    if (!have_frame || retarget_generation > generation) order.Reset();
    // An older server sends no pose time: the capture time stands in.
    const uint64_t pose_time = frame.pose_time_ns() != 0 ? frame.pose_time_ns() : frame.capture_time_ns();
    const SequenceVerdict verdict = order.Observe(source_session, sequence);
    // A clock delivery sends several poses from one newest source frame: the same sequence, a later pose.
    const bool later_pose = verdict.kind == SequenceVerdict::Kind::kDuplicate && pose_time > last_pose_time;
    if (verdict.kind == SequenceVerdict::Kind::kDuplicate && !later_pose) return Drop(DropReason::kDuplicate);
    if (verdict.kind == SequenceVerdict::Kind::kStale) return Drop(DropReason::kStale);
    FrameStore::Header h;
    h.sequence = sequence;
    h.capture_time_ns = frame.capture_time_ns();
    h.source_send_time_ns = frame.source_send_time_ns();
    h.server_receive_time_ns = frame.server_receive_time_ns();
    h.server_send_time_ns = frame.server_send_time_ns();
    h.client_receive_time_ns = receive_ns;
    h.root_position = native::ToVec3(frame.root_position());
    h.root_joint = frame.root_joint();
    h.retarget_generation = retarget_generation;
    h.count = static_cast<uint32_t>(count);
    h.source_session = source_session;
    h.pose_time_ns = pose_time;
    h.timecode = timing::PackTimecode(native::FromWire(frame.timecode()));
    h.kept_index = kept.load(std::memory_order_relaxed);
    store.Write(h, rotations != nullptr ? rotations->Data() : nullptr);
    recent[h.kept_index % Subscriber::kRecentFrames].Write(h, rotations != nullptr ? rotations->Data() : nullptr);
    kept.store(h.kept_index + 1, std::memory_order_release);
    last_pose_time = pose_time;
    have_frame = true;
    generation = retarget_generation;
    frames.fetch_add(1, std::memory_order_relaxed);
    // Only a waiting WaitForFrame costs the writer a lock. The seq_cst fences here and in WaitForFrame
    // (after its increment, before its first Latest) make sure that of the frame just stored and the
    // waiter's increment, at least one side sees the other's.
    std::atomic_thread_fence(std::memory_order_seq_cst);
    if (waiters.load(std::memory_order_seq_cst) > 0) {
      { std::lock_guard lock(wait_mutex); }
      wait_cv.notify_all();
    }
  }


  // A repeat of the newest description (or a late one of an older generation) is not parsed: only a
  // new generation allocates.
  void HandleDescription(const fb::OutputDescription& message) {
    if (message.stream() == nullptr || message.stream()->string_view() != stream) return Drop(DropReason::kUnknownStream);
    descriptions.fetch_add(1, std::memory_order_relaxed);
    const uint32_t described = message.retarget_generation();
    if (described_generation && described <= *described_generation) return;
    Result<native::OutputDescriptionInfo> info = native::ReadOutputDescription(message, where);
    if (!info) return Drop(DropReason::kMalformed);
    AckInfo ack;
    ack.stream = stream;
    ack.status = AckStatus::kOk;
    ack.message = "described by the group: character '" + info->character + "', generation " + std::to_string(described);
    ack.target_joint_count = static_cast<uint32_t>(info->target.size());
    for (const Joint& j : info->target.joints()) ack.target_joints.push_back(j.name);
    described_generation = described;
    std::lock_guard lock(ack_mutex);
    latest_ack = std::move(ack);
  }

  void HandleAck(const fb::SubscriptionAck& message, uint64_t receive_ns) {
    AckInfo ack = native::ReadSubscriptionAck(message);
    if (!session->OnAck(ack, receive_ns)) return Drop(DropReason::kUnknownSubscription);
    acks.fetch_add(1, std::memory_order_relaxed);
    if (ack.heartbeat_interval_ms > 0) heartbeat_interval_ms.store(static_cast<int64_t>(session->heartbeat_interval_ns() / 1'000'000));
    std::lock_guard lock(ack_mutex);
    latest_ack = std::move(ack);
  }

  void HandleChallenge(const fb::Challenge& message, uint64_t receive_ns) {
    const std::span<const uint8_t> token = native::ChallengeToken(message);
    if (!session->OnChallenge(message.request_id(), token, receive_ns)) {
      // A stats request's: the token is this socket's all the same.
      if (message.request_id() == 0 || message.request_id() >= next_stats_id.load(std::memory_order_relaxed)) {
        return Drop(DropReason::kUnknownSubscription);
      }
      session->AdoptToken(token);
    }
    challenges.fetch_add(1, std::memory_order_relaxed);
    {
      std::lock_guard lock(stats_mutex);
      stats_token.assign(session->token().begin(), session->token().end());
      stats_token_changes.fetch_add(1, std::memory_order_relaxed);
    }
    stats_cv.notify_all();
  }

  // Sends whatever the session has due now.
  void SendDue(uint64_t now_ns) {
    for (;;) {
      const SubscriptionSession::Outgoing out = session->Next(now_ns);
      if (out.bytes.empty()) return;
      if (SendControl(out.bytes) && out.kind == SubscriptionSession::Kind::kHeartbeat) {
        heartbeats_sent.fetch_add(1, std::memory_order_relaxed);
      }
    }
  }

  static int PollMsUntil(uint64_t now_ns, uint64_t until_ns) {
    if (until_ns <= now_ns) return 0;
    return static_cast<int>(std::min<uint64_t>((until_ns - now_ns + 999'999) / 1'000'000, INT_MAX));
  }

  void HandleStats(const fb::Stats& message) {
    StatsInfo info = native::ReadStats(message);
    stats.fetch_add(1, std::memory_order_relaxed);
    {
      std::lock_guard lock(stats_mutex);
      stats_replies.push_back(std::move(info));
      // Replies nobody waits for any more (a request that timed out) must not pile up.
      if (stats_replies.size() > kStatsRepliesKept) stats_replies.erase(stats_replies.begin());
    }
    stats_cv.notify_all();
  }

  // Heartbeats, and subscribing again whenever the server forgets us (session.h).
  void Run() {
    while (!stop.load(std::memory_order_acquire)) {
      const uint64_t now = net::MonotonicNowNs();
      if (session) SendDue(now);
      pollfd fds[2] = {{socket.fd(), POLLIN, 0}, {wake_fd, POLLIN, 0}};
      ::poll(fds, 2, session ? PollMsUntil(now, session->next_wake_ns()) : -1);
      if (fds[1].revents != 0) break;
      if (fds[0].revents != 0) Drain();
    }
  }

  void Stop() {
    if (thread.joinable()) {
      stop.store(true, std::memory_order_release);
      const uint64_t one = 1;
      if (::write(wake_fd, &one, sizeof one) < 0) {
        // The eventfd cannot be full after one write; the stop flag is still seen within a heartbeat.
      }
      thread.join();
    }
    if (session) {
      if (const std::span<const uint8_t> bye = session->Unsubscribe(); !bye.empty()) SendControl(bye);
    }
  }
};

}  // namespace animera::client
