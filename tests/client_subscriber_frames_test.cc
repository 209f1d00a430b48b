// SPDX-License-Identifier: MIT
// The Subscriber's frames from a tiny fake server on loopback (client_subscriber_harness.h): the newest
// frame, timecodes, older frames refused, what it does not take counted, reading without allocating,
// and torn-free lock-free reads while frames stream.
#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "client_subscriber_harness.h"

namespace animera::client {
namespace {

using namespace subscriber_harness;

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

uint64_t Drops(const Subscriber& s, DropReason reason) { return s.counters().drops[static_cast<size_t>(reason)]; }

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
