// SPDX-License-Identifier: MIT
//
// The outbox without an engine: frames listed to several addresses, sent in parts when it fills, each
// frame's slot held until its last datagram has gone, frames counted whole or failed, replies kept until
// sent (in buffers reused, so steady replies allocate nothing), and the send time stamped before every
// transmit.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "collecting_transmitter.h"
#include "engine/outbox.h"

namespace animera::engine {
namespace {

// An encoder with `datagrams` datagrams per slot, each of its slot number, which records the send times
// it was stamped with.
class CountingEncoder final : public EgressEncoder {
 public:
  CountingEncoder(size_t slots, size_t datagrams) : bytes_(slots) {
    for (size_t s = 0; s < slots; ++s) {
      for (size_t d = 0; d < datagrams; ++d) bytes_[s].push_back(std::vector<uint8_t>(8, static_cast<uint8_t>(s)));
      views_.emplace_back();
      for (const auto& b : bytes_[s]) views_.back().push_back(b);
    }
  }
  size_t slots() const override { return bytes_.size(); }
  std::span<Quat> Rotations(size_t) override { return {}; }
  void Encode(size_t, const FrameStamps&, Vec3) override {}
  std::span<const std::span<const uint8_t>> Datagrams(size_t slot) const override { return views_[slot]; }
  void StampSendTime(size_t slot, uint64_t now) override { stamps.push_back({slot, now}); }

  std::vector<std::pair<size_t, uint64_t>> stamps;

 private:
  std::vector<std::vector<std::vector<uint8_t>>> bytes_;
  std::vector<std::vector<std::span<const uint8_t>>> views_;
};

net::Endpoint To(uint16_t port) { return net::Endpoint::LoopbackV4(port); }

TEST(Outbox, SendsEachFrameToEveryAddressAndCountsItWhole) {
  test::CollectingTransmitter shell;
  shell.now = 1'000;
  Outbox out(shell, 64);
  CountingEncoder encoder(1, 2);
  size_t in_flight = 0;
  std::vector<net::Endpoint> to;
  shell.seen = [&](const Outbound& o) { to.push_back(*o.to); };
  const net::Endpoint addresses[] = {To(5000), To(5001), To(5002)};  // they stay put until sent, as recipients do
  out.BeginFrame(encoder, 0, in_flight);
  for (const net::Endpoint& address : addresses) out.PushFrame(encoder.Datagrams(0), address, 0, true, 400);
  out.EndFrame();
  EXPECT_EQ(in_flight, 1u) << "the slot waits while its datagrams do";
  EXPECT_EQ(shell.transmits, 0u) << "nothing leaves before the flush";
  out.Flush();
  EXPECT_EQ(in_flight, 0u);
  EXPECT_EQ(shell.transmits, 1u);
  EXPECT_EQ(to, (std::vector<net::Endpoint>{To(5000), To(5000), To(5001), To(5001), To(5002), To(5002)}));
  EXPECT_EQ(out.counts().frames_out, 3u) << "one frame per address";
  EXPECT_EQ(out.counts().frames_failed, 0u);
  EXPECT_EQ(out.counts().server.count(), 3u);
  EXPECT_EQ(out.counts().server.max(), 600u) << "receive 400, sent at 1000";
  ASSERT_EQ(encoder.stamps.size(), 1u);
  EXPECT_EQ(encoder.stamps[0], (std::pair<size_t, uint64_t>{0, 1'000}));
  out.Flush();
  EXPECT_EQ(shell.transmits, 1u) << "an empty outbox sends nothing";
}

TEST(Outbox, AFrameWithADatagramRefusedIsCountedAsFailedAndTheOthersStillGo) {
  test::CollectingTransmitter shell;
  Outbox out(shell, 64);
  CountingEncoder encoder(1, 3);
  size_t in_flight = 0;
  shell.refuse = [](const Outbound& o) { return o.to->port() == 5001 && !o.ends_frame; };
  const net::Endpoint addresses[] = {To(5000), To(5001), To(5002)};
  out.BeginFrame(encoder, 0, in_flight);
  for (const net::Endpoint& address : addresses) out.PushFrame(encoder.Datagrams(0), address, 0, false, 0);
  out.EndFrame();
  out.Flush();
  EXPECT_EQ(shell.datagrams, 9u);
  EXPECT_EQ(out.counts().frames_out, 2u);
  EXPECT_EQ(out.counts().frames_failed, 1u) << "5001 lost two of its three datagrams";
}

TEST(Outbox, AFullOutboxSendsInPartsAndKeepsTheOpenFramesSlot) {
  test::CollectingTransmitter shell;
  shell.now = 7;
  Outbox out(shell, 4);
  CountingEncoder first(1, 3), second(2, 3);
  size_t first_in_flight = 0, second_in_flight = 0;
  const net::Endpoint addresses[] = {To(5000), To(5001), To(5002)};
  out.BeginFrame(first, 0, first_in_flight);
  out.PushFrame(first.Datagrams(0), addresses[0], 0, true, 0);
  out.EndFrame();
  out.BeginFrame(second, 1, second_in_flight);
  out.PushFrame(second.Datagrams(1), addresses[1], 0, true, 0);  // the fourth datagram fills it; the fifth sends
  EXPECT_EQ(shell.transmits, 1u) << "sent in part when full";
  EXPECT_EQ(first_in_flight, 0u) << "the first frame went whole: its slot is free";
  EXPECT_EQ(second_in_flight, 1u) << "the second is still being listed: its slot stays held";
  out.PushFrame(second.Datagrams(1), addresses[2], 0, true, 0);
  out.EndFrame();
  out.Flush();
  EXPECT_EQ(second_in_flight, 0u);
  EXPECT_EQ(shell.datagrams, 9u);
  EXPECT_EQ(out.counts().frames_out, 3u) << "a frame split across two sends is still counted once, whole";
  EXPECT_EQ(second.stamps.size(), 3u) << "its send time stamped before each send that carried part of it";
  EXPECT_EQ(first.stamps.size(), 1u);
}

TEST(Outbox, RepliesKeepTheirBytesAndTheirKeyUntilSent) {
  test::CollectingTransmitter shell;
  Outbox out(shell, 2);
  std::vector<std::string> seen;
  std::vector<bool> keyed;
  shell.seen = [&](const Outbound& o) {
    seen.emplace_back(o.bytes.begin(), o.bytes.end());
    keyed.push_back(o.keyed);
    EXPECT_FALSE(o.is_frame);
  };
  std::vector<uint8_t> bytes;
  for (const std::string text : {"one", "two", "three"}) {
    bytes.assign(text.begin(), text.end());
    out.Reply(bytes, To(6000), 1, text[0] == 't');
    bytes.assign(bytes.size(), '?');  // the outbox holds its own copy
  }
  out.Flush();
  EXPECT_EQ(seen, (std::vector<std::string>{"one", "two", "three"}));
  EXPECT_EQ(keyed, (std::vector<bool>{false, true, true}));
  EXPECT_EQ(out.counts().frames_out, 0u) << "replies are not frames";
}

TEST(Outbox, RepliesReuseTheirBuffers) {
  test::CollectingTransmitter shell;
  size_t sent = 0;
  shell.seen = [&](const Outbound&) { ++sent; };
  Outbox out(shell, 4);
  const net::Endpoint to = To(6000);
  const std::vector<uint8_t> challenge(40, 7);
  auto two_replies = [&] {
    out.Reply(challenge, to, 1, true);
    out.Reply(challenge, to, 1, true);
    out.Flush();
  };
  two_replies();  // the buffers grow once
  const uint64_t before = *test::ThisThreadAllocations();
  for (int i = 0; i < 100; ++i) two_replies();
  EXPECT_EQ(*test::ThisThreadAllocations() - before, 0u);
  EXPECT_EQ(sent, 202u);
}

}  // namespace
}  // namespace animera::engine
