// SPDX-License-Identifier: MIT
// The Subscriber against a tiny fake server on loopback: acknowledgements, newest-frame ordering,
// heartbeats, stats, and torn-free lock-free reads while frames stream.
#include "client/subscriber.h"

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

#include "allocation_counter.h"
#include "client/sampler.h"
#include "net/udp_socket.h"
#include "protocols/native/messages.h"

namespace animera::client {
namespace {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

::testing::AssertionResult Mentions(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << part << "\"";
}

constexpr const char* kStream = "mocap";

constexpr uint64_t kSession = 7;

// A TargetFrame whose every field derives from `sequence`, so a reader can tell a torn copy: rotation j
// is (sequence, j, retarget_generation, 1), the times are sequence*10 + 0..3, the root is (sequence, 0, 0).
std::vector<uint8_t> BuildFrame(uint64_t sequence, uint32_t retarget_generation, size_t joints,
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

// Empty string when `frame` is self-consistent, else what is wrong.
std::string Torn(const TargetFrame& frame) {
  const uint64_t s = frame.sequence;
  const float fs = static_cast<float>(s);
  if (frame.capture_time_ns != s * 10 || frame.source_send_time_ns != s * 10 + 1 ||
      frame.server_receive_time_ns != s * 10 + 2 || frame.server_send_time_ns != s * 10 + 3) {
    return "times do not match sequence " + std::to_string(s);
  }
  if (frame.root_position.x != fs) return "root does not match sequence " + std::to_string(s);
  for (size_t j = 0; j < frame.rotations.size(); ++j) {
    const Quat& q = frame.rotations[j];
    if (q.x != fs || q.y != static_cast<float>(j) || q.z != static_cast<float>(frame.retarget_generation) || q.w != 1.0f) {
      return "rotation " + std::to_string(j) + " does not match sequence " + std::to_string(s);
    }
  }
  return {};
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

SubscriptionRequest Request() {
  SubscriptionRequest r;
  r.stream = kStream;
  r.character = "humanik";
  return r;
}

SubscriberOptions Quick() {
  SubscriberOptions o;
  o.ack_timeout = milliseconds(500);
  return o;
}

Subscriber SubscribeOrDie(FakeServer& server, SubscriberOptions options = Quick()) {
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

uint64_t Drops(const Subscriber& s, DropReason reason) { return s.counters().drops[static_cast<size_t>(reason)]; }

TEST(Subscriber, SubscribesAndReturnsTheAck) {
  FakeServer server;
  Result<Subscriber> s = Subscriber::Subscribe(server.endpoint(), Request(), Quick());
  ASSERT_TRUE(s.ok()) << s.message();
  const AckInfo ack = s->ack();
  EXPECT_EQ(ack.status, AckStatus::kOk);
  EXPECT_EQ(ack.message, "rig ready");
  EXPECT_EQ(ack.target_joints, (std::vector<std::string>{"Hips", "Spine", "Neck", "Head"}));
  EXPECT_EQ(s->heartbeat_interval(), milliseconds(50));
  EXPECT_NE(s->request_id(), 0u);
  EXPECT_EQ(ack.request_id, s->request_id());
  const auto request = server.request();
  ASSERT_TRUE(request.has_value());
  EXPECT_EQ(request->stream, kStream);
  EXPECT_EQ(request->character, "humanik");
  EXPECT_EQ(server.client().port(), s->local_endpoint().port());
  EXPECT_EQ(s->counters().acks, 1u);
  TargetFrame frame;
  EXPECT_FALSE(s->Latest(frame));
}

TEST(Subscriber, LatestReturnsTheNewestFrame) {
  FakeServer server;
  Subscriber s = SubscribeOrDie(server);
  const uint64_t before = net::MonotonicNowNs();
  for (uint64_t q = 1; q <= 3; ++q) server.SendFrame(q);
  TargetFrame frame;
  frame.rotations.reserve(kMaxJoints);
  ASSERT_TRUE(s.WaitForFrame(2, std::chrono::seconds(1), frame));
  EXPECT_EQ(frame.sequence, 3u);
  EXPECT_EQ(Torn(frame), "");
  EXPECT_EQ(frame.stream, kStream);
  EXPECT_EQ(frame.rotations.size(), 4u);
  EXPECT_EQ(frame.retarget_generation, 1u);
  EXPECT_EQ(frame.root_joint, 0);
  EXPECT_EQ(frame.source_session, kSession);
  EXPECT_GE(frame.client_receive_time_ns, before);
  EXPECT_LE(frame.client_receive_time_ns, net::MonotonicNowNs());
  TargetFrame again;
  ASSERT_TRUE(s.Latest(again));
  EXPECT_EQ(again.sequence, 3u);
  EXPECT_EQ(again.rotations, frame.rotations);
  EXPECT_TRUE(Eventually([&] { return s.counters().frames == 3; }));
}

TEST(Subscriber, AFramesTimecodeIsReadAndAFrameWithoutOneHasNone) {
  FakeServer server;
  Subscriber s = SubscribeOrDie(server);
  TargetFrame frame;
  frame.rotations.reserve(kMaxJoints);
  const timing::Timecode df{1, 0, 0, 2, {30000, 1001, true}};
  server.Send(BuildFrame(1, 1, 4, kStream, kSession, df));
  ASSERT_TRUE(s.WaitForFrame(0, std::chrono::seconds(1), frame));
  ASSERT_TRUE(frame.timecode.has_value());
  EXPECT_EQ(*frame.timecode, df);
  server.SendFrame(2);
  ASSERT_TRUE(s.WaitForFrame(1, std::chrono::seconds(1), frame));
  EXPECT_FALSE(frame.timecode.has_value());
  // The recent frames keep theirs.
  ASSERT_TRUE(s.Recent(0, frame));
  EXPECT_EQ(frame.timecode, df);
}

TEST(Subscriber, OlderFramesDoNotReplaceANewerOne) {
  FakeServer server;
  Subscriber s = SubscribeOrDie(server);
  TargetFrame frame;
  server.SendFrame(10);
  ASSERT_TRUE(s.WaitForFrame(0, std::chrono::seconds(1), frame));
  for (uint64_t q : {7, 8, 9}) server.SendFrame(q);
  server.SendFrame(10);
  EXPECT_TRUE(Eventually([&] { return Drops(s, DropReason::kStale) == 3; }));
  EXPECT_TRUE(Eventually([&] { return Drops(s, DropReason::kDuplicate) == 1; }));
  ASSERT_TRUE(s.Latest(frame));
  EXPECT_EQ(frame.sequence, 10u);

  // A new rig generation resets the order; frames of the old one are then stale.
  server.SendFrame(2, 2);
  ASSERT_TRUE(Eventually([&] { return s.Latest(frame) && frame.retarget_generation == 2; }));
  EXPECT_EQ(frame.sequence, 2u);
  server.SendFrame(50, 1);
  EXPECT_TRUE(Eventually([&] { return Drops(s, DropReason::kStale) == 4; }));
  ASSERT_TRUE(s.Latest(frame));
  EXPECT_EQ(frame.sequence, 2u);

  // A source restart (a new session) is kept though its sequence is lower; the retired session's late
  // frames are then stale.
  server.SendFrame(1, 2, 8);
  ASSERT_TRUE(Eventually([&] { return s.Latest(frame) && frame.source_session == 8; }));
  EXPECT_EQ(frame.sequence, 1u);
  server.SendFrame(500, 2, kSession);
  EXPECT_TRUE(Eventually([&] { return Drops(s, DropReason::kStale) == 5; }));
  ASSERT_TRUE(s.Latest(frame));
  EXPECT_EQ(frame.source_session, 8u);

  // A restart without a new session: far more than the window behind the newest.
  server.SendFrame(20000, 2, 8);
  ASSERT_TRUE(s.WaitForFrame(19999, std::chrono::seconds(1), frame));
  server.SendFrame(3, 2, 8);
  ASSERT_TRUE(Eventually([&] { return s.Latest(frame) && frame.sequence == 3; }));
  EXPECT_EQ(s.counters().frames, 5u);
}

TEST(Subscriber, SendsHeartbeatsAtTheInterval) {
  FakeServer server({{milliseconds(0), AckStatus::kOk, "ok"}}, 40);
  Subscriber s = SubscribeOrDie(server);
  std::this_thread::sleep_for(milliseconds(420));
  const std::vector<Clock::time_point> beats = server.heartbeats();
  // About ten in 420 ms; scheduling on a loaded machine may delay a few.
  ASSERT_GE(beats.size(), 7u);
  EXPECT_LE(beats.size(), 11u);
  const double mean_ms = std::chrono::duration<double, std::milli>(beats.back() - beats.front()).count() /
                         static_cast<double>(beats.size() - 1);
  EXPECT_NEAR(mean_ms, 40.0, 10.0);
  EXPECT_GE(s.counters().heartbeats_sent, beats.size());
}

TEST(Subscriber, ErrorAckFailsWithTheServerMessage) {
  FakeServer server({{milliseconds(0), AckStatus::kError, "no rig named 'humanik' in the configuration"}});
  Result<Subscriber> s = Subscriber::Subscribe(server.endpoint(), Request(), Quick());
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Mentions(s.message(), "no rig named 'humanik' in the configuration"));
  EXPECT_TRUE(Mentions(s.message(), kStream));
  EXPECT_TRUE(Mentions(s.message(), server.endpoint().ToString()));
}

TEST(Subscriber, NoAnswerFailsAfterTheTimeout) {
  FakeServer server(std::vector<FakeServer::Reply>{});  // never answers
  SubscriberOptions options;
  options.ack_timeout = milliseconds(300);
  options.send_attempts = 3;
  const auto start = Clock::now();
  Result<Subscriber> s = Subscriber::Subscribe(server.endpoint(), Request(), options);
  const auto elapsed = Clock::now() - start;
  ASSERT_FALSE(s.ok());
  EXPECT_GE(elapsed, milliseconds(300));
  EXPECT_LT(elapsed, milliseconds(800));
  EXPECT_TRUE(Mentions(s.message(), "no answer within 300 ms"));
  EXPECT_TRUE(Mentions(s.message(), server.endpoint().ToString()));
  EXPECT_TRUE(Eventually([&] { return server.subscribes() == 3; }));
}

TEST(Subscriber, WaitsThroughPendingForTheOk) {
  FakeServer server({{milliseconds(0), AckStatus::kPending, "waiting for 'mocap' to announce"},
                     {milliseconds(120), AckStatus::kOk, "rig built"}},
                    30);
  Result<Subscriber> s = Subscriber::Subscribe(server.endpoint(), Request(), Quick());
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(s->ack().status, AckStatus::kOk);
  EXPECT_EQ(s->ack().message, "rig built");
  EXPECT_EQ(server.subscribes(), 1);      // no resend once the server answered
  EXPECT_GE(server.heartbeats().size(), 2u);  // the pending subscription was kept alive
}

TEST(Subscriber, StillPendingAtTheTimeoutFails) {
  FakeServer server({{milliseconds(0), AckStatus::kPending, "waiting for 'mocap' to announce"}});
  SubscriberOptions options;
  options.ack_timeout = milliseconds(200);
  Result<Subscriber> s = Subscriber::Subscribe(server.endpoint(), Request(), options);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Mentions(s.message(), "still pending after 200 ms"));
  EXPECT_TRUE(Mentions(s.message(), "waiting for 'mocap' to announce"));
  // The server held a pending subscription: it is ended.
  EXPECT_TRUE(Eventually([&] { return server.unsubscribes() == 1; }));
}

TEST(Subscriber, RequestStatsReturnsTheReply) {
  FakeServer server;
  Subscriber s = SubscribeOrDie(server);
  Result<StatsInfo> stats = s.RequestStats(milliseconds(500));
  ASSERT_TRUE(stats.ok()) << stats.message();
  EXPECT_EQ(stats->frames_in, 123u);
  ASSERT_EQ(stats->streams.size(), 1u);
  EXPECT_EQ(stats->streams[0].name, kStream);
  Result<StatsInfo> second = s.RequestStats(milliseconds(500));
  ASSERT_TRUE(second.ok()) << second.message();
  EXPECT_NE(second->request_id, stats->request_id);
  EXPECT_EQ(s.counters().stats, 2u);
}

TEST(Subscriber, DestructorUnsubscribes) {
  FakeServer server;
  {
    Subscriber s = SubscribeOrDie(server);
    EXPECT_EQ(server.unsubscribes(), 0);
  }
  EXPECT_TRUE(Eventually([&] { return server.unsubscribes() == 1; }));
}

TEST(Subscriber, CountsWhatItDoesNotTake) {
  FakeServer server;
  Subscriber s = SubscribeOrDie(server);
  const std::vector<uint8_t> junk(32, 0xAB);
  server.Send(junk);
  server.Send(BuildFrame(5, 1, 4, "other-stream"));
  flatbuffers::FlatBufferBuilder b;
  native::BuildStatsRequest(b, 1);  // a valid message, but one a client never takes
  server.Send(native::Bytes(b));
  EXPECT_TRUE(Eventually([&] { return Drops(s, DropReason::kUnknownIdentifier) == 1; }));
  EXPECT_TRUE(Eventually([&] { return Drops(s, DropReason::kUnknownStream) == 1; }));
  EXPECT_TRUE(Eventually([&] { return Drops(s, DropReason::kWrongPort) == 1; }));
  TargetFrame frame;
  EXPECT_FALSE(s.Latest(frame));
  EXPECT_EQ(s.counters().frames, 0u);
}

TEST(Subscriber, ReceivingAndReadingFramesAllocatesNothing) {
  FakeServer server({{milliseconds(0), AckStatus::kOk, "ok"}}, 10000);  // no heartbeat in the window
  Subscriber s = SubscribeOrDie(server);
  std::vector<std::vector<uint8_t>> frames;
  for (uint64_t q = 1; q <= 200; ++q) frames.push_back(BuildFrame(q, 1, 1 + q % 64));
  TargetFrame frame;
  frame.rotations.reserve(kMaxJoints);
  server.Send(frames[0]);
  ASSERT_TRUE(s.WaitForFrame(0, std::chrono::seconds(1), frame));  // the first copy sets out.stream
  const uint64_t before = test::Allocations();
  for (size_t i = 1; i < frames.size(); ++i) server.Send(frames[i]);
  const bool got = s.WaitForFrame(199, std::chrono::seconds(1), frame);
  const uint64_t allocations = test::Allocations() - before;
  ASSERT_TRUE(got);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(Torn(frame), "");
}

TEST(Subscriber, ReaderNeverSeesATornFrame) {
  FakeServer server;
  Subscriber s = SubscribeOrDie(server);
  constexpr uint64_t kFrames = 20000;
  std::atomic<bool> done{false};
  std::atomic<uint64_t> reads{0}, distinct{0};
  std::string failure;
  std::thread reader([&] {
    TargetFrame frame;
    frame.rotations.reserve(kMaxJoints);
    uint64_t last = 0;
    while (!done.load()) {
      if (!s.Latest(frame)) continue;
      reads.fetch_add(1);
      const std::string torn = Torn(frame);
      // Joint counts vary with the sequence, so a count from another frame is caught too.
      if (torn.empty() && frame.rotations.size() != 1 + frame.sequence % 64) {
        failure = "frame " + std::to_string(frame.sequence) + " has " + std::to_string(frame.rotations.size()) + " rotations";
        break;
      }
      if (!torn.empty()) {
        failure = torn;
        break;
      }
      if (frame.sequence < last) {
        failure = "went back from " + std::to_string(last) + " to " + std::to_string(frame.sequence);
        break;
      }
      if (frame.sequence != last) distinct.fetch_add(1);
      last = frame.sequence;
    }
  });
  for (uint64_t q = 1; q <= kFrames; ++q) {
    server.Send(BuildFrame(q, 1, 1 + q % 64));
    // Small pauses keep the client's socket buffer from overflowing most of the stream.
    if (q % 64 == 0) std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  TargetFrame last;
  s.WaitForFrame(kFrames - 1, std::chrono::seconds(1), last);
  done.store(true);
  reader.join();
  EXPECT_EQ(failure, "");
  EXPECT_GT(reads.load(), 1000u);
  EXPECT_GT(distinct.load(), 100u);
  EXPECT_GT(s.counters().frames, kFrames / 2);
}

}  // namespace
}  // namespace animera::client

namespace animera::client {
namespace {

// A frame of joints turning at constant angular velocity, stamped with its capture instant on a source
// clock unrelated to ours (pose_time_ns as a server sends it for latest delivery).
std::vector<uint8_t> BuildMovingFrame(uint64_t sequence, uint64_t capture_ns, const std::vector<Quat>& pose, Vec3 root) {
  flatbuffers::FlatBufferBuilder b;
  const auto name = b.CreateString(kStream);
  std::vector<fb::Quat> q;
  for (const Quat& r : pose) q.emplace_back(r.x, r.y, r.z, r.w);
  const auto rotations = b.CreateVectorOfStructs(q);
  const fb::Vec3 root_position(root.x, root.y, root.z);
  fb::TargetFrameBuilder f(b);
  f.add_stream(name);
  f.add_sequence(sequence);
  f.add_capture_time_ns(capture_ns);
  f.add_rotations(rotations);
  f.add_root_position(&root_position);
  f.add_root_joint(0);
  f.add_retarget_generation(1);
  f.add_source_session(kSession);
  f.add_pose_time_ns(capture_ns);
  b.Finish(f.Finish(), fb::TargetFrameIdentifier());
  const std::span<const uint8_t> bytes = native::Bytes(b);
  return {bytes.begin(), bytes.end()};
}

TEST(Sampler, SamplesTheReceivedFramesOnTheSourceTimelineAtRenderTime) {
  FakeServer server({{milliseconds(0), AckStatus::kOk, "ok"}}, 10000);
  Subscriber s = SubscribeOrDie(server);
  // Joint j turns about axis_j at omega_j rad/s; the root moves at 50 units/s along x.
  const glm::dvec3 axes[3] = {{0, 1, 0}, {1, 0.5, 0}, {0.2, -0.3, 1}};
  const double omega[3] = {2.0, -3.5, 5.0};
  const auto truth = [&](size_t j, double seconds) {
    return FromGlm(glm::angleAxis(omega[j] * seconds, glm::normalize(axes[j])));
  };
  constexpr uint64_t kEpoch = 5'000'000'000'000, kPeriod = 10'000'000;  // a source clock 5000 s away; 100 fps
  std::vector<std::vector<uint8_t>> frames;
  for (uint64_t k = 1; k <= 80; ++k) {
    const double t = static_cast<double>(k * kPeriod) * 1e-9;
    frames.push_back(BuildMovingFrame(k, kEpoch + k * kPeriod, {truth(0, t), truth(1, t), truth(2, t)},
                                      Vec3(static_cast<float>(50 * t), 0, 0)));
  }
  // The render loop is the clock. Continued at full speed past the newest frame, so that a sample taken
  // before its frame came is exact too (the default share of the speed: Timeline tests).
  timing::TimelineOptions full_speed;
  full_speed.continuation_gain = 1;
  Sampler clock(s, timing::ClockDelivery(0, 1), full_speed);
  Sampler latest(s, timing::Delivery{});
  SampledFrame out, newest;
  out.rotations.reserve(3);
  newest.rotations.reserve(3);
  const uint64_t* mine = test::ThisThreadAllocations();
  uint64_t allocations_before = 0, last_pose = 0;
  size_t sampled = 0, interpolated = 0;
  double worst = 0, worst_root = 0;
  const Clock::time_point start = Clock::now();
  for (size_t k = 0; k < frames.size(); ++k) {
    std::this_thread::sleep_until(start + std::chrono::nanoseconds(k * kPeriod));
    server.Send(frames[k]);
    // An engine rendering at about twice the source's rate.
    for (int half : {0, 1}) {
      std::this_thread::sleep_until(start + std::chrono::nanoseconds(k * kPeriod + static_cast<uint64_t>(half) * kPeriod / 2 + 1'000'000));
      if (!clock.Sample(net::MonotonicNowNs(), out) || !latest.Sample(net::MonotonicNowNs(), newest)) continue;
      if (sampled++ == 0) allocations_before = *mine;  // the first Sample sizes the output
      EXPECT_GE(out.pose_time_ns, last_pose) << "sample " << sampled;
      last_pose = out.pose_time_ns;
      EXPECT_LE(out.pose_time_ns, newest.pose_time_ns + 2 * kPeriod);
      interpolated += out.kind == timing::SampleKind::kInterpolated;
      // A held sample stands for its own instant and shows a frame's pose: before the first frame, the
      // first one's; past the continuation's bound (a frame late), the pose at the bound.
      const uint64_t shown = out.kind != timing::SampleKind::kHeld ? out.pose_time_ns
                             : out.pose_time_ns < newest.pose_time_ns ? kEpoch + kPeriod
                                                                      : newest.pose_time_ns + kPeriod;
      const double t = static_cast<double>(static_cast<int64_t>(shown - kEpoch)) * 1e-9;
      for (size_t j = 0; j < 3; ++j) worst = std::max(worst, AngleBetween(out.rotations[j], truth(j, t)));
      worst_root = std::max(worst_root, std::abs(static_cast<double>(out.root_position.x) - 50 * t));
    }
  }
  const uint64_t allocations = *mine - allocations_before;
  EXPECT_GT(sampled, 100u);
  EXPECT_GT(interpolated, sampled / 2) << "most samples fall between two frames";
  EXPECT_LT(worst, 1e-5) << "radians: interpolation and continuation are exact for constant angular velocity";
  EXPECT_LT(worst_root, 1e-3);
  EXPECT_EQ(clock.missed(), 0u);
  EXPECT_EQ(allocations, 0u) << "Sample after the first";
}

}  // namespace
}  // namespace animera::client
