// SPDX-License-Identifier: MIT
//
// For the Subscriber's tests (client_subscriber_*_test.cc): a tiny fake server on loopback that answers as
// the server does, TargetFrames whose every field derives from their sequence, and a subscription to it.
#pragma once

#include <poll.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "client/subscriber.h"
#include "net/udp_socket.h"
#include "protocols/native/messages.h"

namespace animera::client::subscriber_harness {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

inline constexpr const char* kStream = "mocap";

inline constexpr uint64_t kSession = 7;

// A TargetFrame whose every field derives from `sequence`, so a reader can tell a torn copy: rotation j
// is (sequence, j, retarget_generation, 1), the times are sequence*10 + 0..3, the root is (sequence, 0, 0).
inline std::vector<uint8_t> BuildFrame(uint64_t sequence, uint32_t retarget_generation, size_t joints,
                                       std::string_view stream = kStream, uint64_t session = kSession,
                                       std::optional<timing::Timecode> timecode = std::nullopt) {
  flatbuffers::FlatBufferBuilder b;
  const auto name = b.CreateString(stream.data(), stream.size());
  std::vector<fb::Quat> q;
  for (size_t j = 0; j < joints; ++j) {
    q.emplace_back(static_cast<float>(sequence), static_cast<float>(j), static_cast<float>(retarget_generation), 1.0f);
  }
  const auto rotations = b.CreateVectorOfStructs(q);
  const fb::Vec3 root(static_cast<float>(sequence), 0, 0);
  fb::TargetFrameBuilder f(b);
  f.add_stream(name);
  f.add_sequence(sequence);
  f.add_capture_time_ns(sequence * 10);
  f.add_source_send_time_ns(sequence * 10 + 1);
  f.add_server_receive_time_ns(sequence * 10 + 2);
  f.add_server_send_time_ns(sequence * 10 + 3);
  f.add_rotations(rotations);
  f.add_root_position(&root);
  f.add_root_joint(0);
  f.add_retarget_generation(retarget_generation);
  f.add_source_session(session);
  const fb::Timecode wire = timecode ? native::ToWire(*timecode) : fb::Timecode();
  if (timecode) f.add_timecode(&wire);
  b.Finish(f.Finish(), fb::TargetFrameIdentifier());
  const std::span<const uint8_t> bytes = native::Bytes(b);
  return {bytes.begin(), bytes.end()};
}

// Answers like the server: acks on a script, heartbeats recorded, StatsRequests answered.
class FakeServer {
 public:
  struct Reply {
    milliseconds delay;  // after the first Subscribe
    AckStatus status;
    std::string message;
  };

  explicit FakeServer(std::vector<Reply> replies = {{milliseconds(0), AckStatus::kOk, "rig ready"}},
                      uint32_t heartbeat_ms = 50)
      : replies_(std::move(replies)), heartbeat_ms_(heartbeat_ms) {
    Result<net::UdpSocket> socket = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0));
    EXPECT_TRUE(socket.ok()) << socket.message();
    if (socket.ok()) socket_ = std::move(*socket);
    thread_ = std::thread([this] { Run(); });
  }
  ~FakeServer() {
    stop_.store(true);
    thread_.join();
  }

  net::Endpoint endpoint() const { return socket_.LocalEndpoint(); }

  void Send(std::span<const uint8_t> bytes) {
    const net::Endpoint to = client();
    ASSERT_TRUE(to.valid()) << "no client has subscribed";
    ASSERT_EQ(socket_.SendTo(bytes, to), 0);
  }
  void SendFrame(uint64_t sequence, uint32_t retarget_generation = 1, uint64_t session = kSession) {
    Send(BuildFrame(sequence, retarget_generation, 4, kStream, session));
  }

  net::Endpoint client() const {
    std::lock_guard lock(mutex_);
    return client_;
  }
  int subscribes() const {
    std::lock_guard lock(mutex_);
    return subscribes_;
  }
  int unsubscribes() const {
    std::lock_guard lock(mutex_);
    return unsubscribes_;
  }
  std::vector<Clock::time_point> heartbeats() const {
    std::lock_guard lock(mutex_);
    return heartbeats_;
  }
  std::optional<SubscriptionRequest> request() const {
    std::lock_guard lock(mutex_);
    return request_;
  }

 private:
  void Run() {
    net::ReceiveBatch batch(8);
    std::optional<Clock::time_point> first_subscribe;
    size_t next_reply = 0;
    while (!stop_.load()) {
      pollfd p{socket_.fd(), POLLIN, 0};
      ::poll(&p, 1, 2);
      if (socket_.Receive(batch) > 0) {
        for (const net::ReceivedDatagram& d : batch.datagrams()) Handle(d, first_subscribe);
      }
      while (first_subscribe && next_reply < replies_.size() && Clock::now() >= *first_subscribe + replies_[next_reply].delay) {
        SendAck(replies_[next_reply++]);
      }
    }
  }

  void Handle(const net::ReceivedDatagram& d, std::optional<Clock::time_point>& first_subscribe) {
    const native::Inspection in = native::Inspect(d.bytes);
    if (in.drop != DropReason::kNone) return;
    if (in.kind == native::MessageKind::kSubscription) {
      Result<SubscriptionRequest> r =
          native::ReadSubscription(*flatbuffers::GetRoot<fb::Subscription>(d.bytes.data()), "client");
      ASSERT_TRUE(r.ok()) << r.message();
      std::lock_guard lock(mutex_);
      switch (r->action) {
        case SubscriptionAction::kSubscribe:
          ++subscribes_;
          client_ = d.sender;
          request_ = *r;
          if (!first_subscribe) first_subscribe = Clock::now();
          break;
        case SubscriptionAction::kHeartbeat:
          EXPECT_EQ(r->request_id, request_ ? request_->request_id : 0);
          heartbeats_.push_back(Clock::now());
          break;
        case SubscriptionAction::kUnsubscribe:
          ++unsubscribes_;
          break;
      }
    } else if (in.kind == native::MessageKind::kStatsRequest) {
      StatsInfo stats;
      stats.request_id = flatbuffers::GetRoot<fb::StatsRequest>(d.bytes.data())->request_id();
      stats.frames_in = 123;
      stats.subscribers = 1;
      stats.streams.push_back({kStream, 120, 2, 0, false, 1});
      flatbuffers::FlatBufferBuilder b;
      native::BuildStats(b, stats);
      socket_.SendTo(native::Bytes(b), d.sender);
    }
  }

  void SendAck(const Reply& reply) {
    AckInfo ack;
    {
      std::lock_guard lock(mutex_);
      ack.stream = request_->stream;
      ack.request_id = request_->request_id;
    }
    ack.status = reply.status;
    ack.message = reply.message;
    ack.target_joints = {"Hips", "Spine", "Neck", "Head"};
    ack.mapped = 4;
    ack.heartbeat_interval_ms = heartbeat_ms_;
    ack.expiry_ms = 5 * heartbeat_ms_;
    flatbuffers::FlatBufferBuilder b;
    native::BuildSubscriptionAck(b, ack);
    socket_.SendTo(native::Bytes(b), client());
  }

  net::UdpSocket socket_;
  std::vector<Reply> replies_;
  uint32_t heartbeat_ms_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  net::Endpoint client_;
  int subscribes_ = 0, unsubscribes_ = 0;
  std::vector<Clock::time_point> heartbeats_;
  std::optional<SubscriptionRequest> request_;
};

inline SubscriptionRequest Request() {
  SubscriptionRequest r;
  r.stream = kStream;
  r.character = "humanik";
  return r;
}

inline SubscriberOptions Quick() {
  SubscriberOptions o;
  o.ack_timeout = milliseconds(500);
  return o;
}

inline Subscriber SubscribeOrDie(FakeServer& server, SubscriberOptions options = Quick()) {
  Result<Subscriber> s = Subscriber::Subscribe(server.endpoint(), Request(), options);
  if (!s.ok()) ADD_FAILURE() << s.message();
  return std::move(s).value();
}

// Polls `condition` for up to a second.
template <class F>
bool Eventually(F condition) {
  const auto deadline = Clock::now() + std::chrono::seconds(1);
  while (Clock::now() < deadline) {
    if (condition()) return true;
    std::this_thread::sleep_for(milliseconds(1));
  }
  return condition();
}

}  // namespace animera::client::subscriber_harness
