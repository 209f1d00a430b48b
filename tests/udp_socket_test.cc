// SPDX-License-Identifier: MIT
// Endpoints and batched UDP sockets over real loopback sockets.
#include "net/udp_socket.h"

#include <poll.h>
#include <time.h>

#include <chrono>
#include <cerrno>
#include <cstdint>
#include <string>
#include <thread>
#include <unordered_map>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "net/endpoint.h"

namespace animera::net {
namespace {

::testing::AssertionResult Mentions(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << part << "\"";
}

UdpSocket BindOrFail(const Endpoint& local, const SocketOptions& options = {}) {
  Result<UdpSocket> socket = UdpSocket::Bind(local, options);
  EXPECT_TRUE(socket.ok()) << socket.message();
  return socket.ok() ? std::move(socket).value() : UdpSocket();
}

// A distinct, checkable payload: datagram i of `size` bytes.
std::vector<uint8_t> Payload(size_t i, size_t size) {
  std::vector<uint8_t> bytes(size);
  for (size_t k = 0; k < size; ++k) bytes[k] = static_cast<uint8_t>(i * 31 + k * 7);
  return bytes;
}

// Receives until `count` datagrams arrived or a second passed; loopback delivery is normally
// immediate, the wait only keeps a loaded machine from failing the test.
std::vector<std::vector<uint8_t>> ReceiveAll(UdpSocket& socket, ReceiveBatch& batch, size_t count,
                                             std::vector<Endpoint>* senders = nullptr) {
  std::vector<std::vector<uint8_t>> got;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (got.size() < count && std::chrono::steady_clock::now() < deadline) {
    pollfd p{socket.fd(), POLLIN, 0};
    ::poll(&p, 1, 10);
    const int n = socket.Receive(batch);
    EXPECT_GE(n, 0) << ErrnoText(n);
    for (const ReceivedDatagram& d : batch.datagrams()) {
      got.emplace_back(d.bytes.begin(), d.bytes.end());
      if (senders != nullptr) senders->push_back(d.sender);
    }
  }
  return got;
}

TEST(Endpoint, ParsesIpv4) {
  Result<Endpoint> e = Endpoint::Parse("127.0.0.1:47800");
  ASSERT_TRUE(e.ok()) << e.message();
  EXPECT_TRUE(e->is_v4());
  EXPECT_EQ(e->port(), 47800);
  EXPECT_EQ(*e, Endpoint::LoopbackV4(47800));
  EXPECT_EQ(e->ToString(), "127.0.0.1:47800");
}

TEST(Endpoint, ParsesBracketedIpv6) {
  Result<Endpoint> e = Endpoint::Parse("[::1]:47801");
  ASSERT_TRUE(e.ok()) << e.message();
  EXPECT_TRUE(e->is_v6());
  EXPECT_EQ(e->port(), 47801);
  EXPECT_EQ(*e, Endpoint::LoopbackV6(47801));
  EXPECT_EQ(e->ToString(), "[::1]:47801");
}

TEST(Endpoint, ResolvesLocalhost) {
  Result<Endpoint> e = Endpoint::Parse("localhost:47800");
  ASSERT_TRUE(e.ok()) << e.message();
  EXPECT_EQ(e->port(), 47800);
  // IPv4 is preferred when the name has both.
  if (e->is_v4()) EXPECT_EQ(*e, Endpoint::LoopbackV4(47800));
  else EXPECT_EQ(*e, Endpoint::LoopbackV6(47800));
}

TEST(Endpoint, AcceptsPortZeroAndBounds) {
  Result<Endpoint> zero = Endpoint::Parse("0.0.0.0:0");
  ASSERT_TRUE(zero.ok()) << zero.message();
  EXPECT_EQ(zero->port(), 0);
  EXPECT_EQ(*zero, Endpoint::AnyV4(0));
  Result<Endpoint> top = Endpoint::Parse("[::]:65535");
  ASSERT_TRUE(top.ok()) << top.message();
  EXPECT_EQ(top->port(), 65535);
  EXPECT_EQ(*top, Endpoint::AnyV6(65535));
}

TEST(Endpoint, ToStringParsesBack) {
  for (const Endpoint& e : {Endpoint::LoopbackV4(1), Endpoint::AnyV6(47800), Endpoint::LoopbackV6(0)}) {
    Result<Endpoint> back = Endpoint::Parse(e.ToString());
    ASSERT_TRUE(back.ok()) << back.message();
    EXPECT_EQ(*back, e) << e.ToString();
  }
  EXPECT_EQ(Endpoint().ToString(), "(none)");
  EXPECT_FALSE(Endpoint().valid());
}

TEST(Endpoint, RejectsBadTextNamingIt) {
  struct Case {
    const char* text;
    const char* why;
  };
  const Case cases[] = {
      {"127.0.0.1", "host:port"},
      {"127.0.0.1:", "port is empty"},
      {":47800", "host is empty"},
      {"127.0.0.1:http", "not a number"},
      {"127.0.0.1:65536", "larger than 65535"},
      {"127.0.0.1:-1", "not a number"},
      {"::1:47800", "brackets"},
      {"[::1:47800", "closing ']'"},
      {"[::1]47800", "':port'"},
      {"[not-an-address]:1", "not an IPv6 address"},
      {"[127.0.0.1]:1", "not an IPv6 address"},
  };
  for (const Case& c : cases) {
    Result<Endpoint> e = Endpoint::Parse(c.text);
    ASSERT_FALSE(e.ok()) << c.text;
    EXPECT_TRUE(Mentions(e.message(), c.text));
    EXPECT_TRUE(Mentions(e.message(), c.why));
  }
}

TEST(Endpoint, EqualityAndHashKeyAMap) {
  std::unordered_map<Endpoint, int> map;
  map[Endpoint::LoopbackV4(1000)] = 1;
  map[Endpoint::LoopbackV4(1001)] = 2;
  map[Endpoint::LoopbackV6(1000)] = 3;
  map[*Endpoint::Parse("127.0.0.1:1000")] += 10;
  EXPECT_EQ(map.size(), 3u);
  EXPECT_EQ(map[Endpoint::LoopbackV4(1000)], 11);
  EXPECT_NE(Endpoint::LoopbackV4(1000), Endpoint::LoopbackV4(1001));
  EXPECT_NE(Endpoint::LoopbackV4(1000), Endpoint::AnyV4(1000));
  EXPECT_NE(Endpoint::LoopbackV4(1000), Endpoint::LoopbackV6(1000));
  EXPECT_EQ(Endpoint::LoopbackV6(5).Hash(), Endpoint::LoopbackV6(5).WithPort(5).Hash());
}

TEST(UdpSocket, BindsAndReadsPortBack) {
  UdpSocket socket = BindOrFail(Endpoint::LoopbackV4(0));
  ASSERT_TRUE(socket.is_open());
  const Endpoint local = socket.LocalEndpoint();
  EXPECT_TRUE(local.is_v4());
  EXPECT_NE(local.port(), 0);
  EXPECT_EQ(local, Endpoint::LoopbackV4(local.port()));
}

TEST(UdpSocket, BindErrorNamesTheEndpoint) {
  UdpSocket first = BindOrFail(Endpoint::LoopbackV4(0));
  const Endpoint taken = first.LocalEndpoint();
  Result<UdpSocket> second = UdpSocket::Bind(taken);
  ASSERT_FALSE(second.ok());
  EXPECT_TRUE(Mentions(second.message(), taken.ToString()));
  EXPECT_TRUE(Mentions(second.message(), ErrnoText(EADDRINUSE)));
}

TEST(UdpSocket, MoveTransfersTheDescriptor) {
  UdpSocket a = BindOrFail(Endpoint::LoopbackV4(0));
  const int fd = a.fd();
  UdpSocket b = std::move(a);
  EXPECT_EQ(b.fd(), fd);
  EXPECT_FALSE(a.is_open());  // NOLINT: moved-from state is specified
  b.Close();
  EXPECT_FALSE(b.is_open());
}

TEST(UdpSocket, BatchOfFiftyArrivesIntact) {
  UdpSocket receiver = BindOrFail(Endpoint::LoopbackV4(0), SocketOptions{.receive_buffer_bytes = 4 << 20});
  UdpSocket sender = BindOrFail(Endpoint::LoopbackV4(0));
  const Endpoint to = receiver.LocalEndpoint();

  constexpr size_t kCount = 50;
  std::vector<std::vector<uint8_t>> sent;
  SendBatch batch(kCount);
  for (size_t i = 0; i < kCount; ++i) sent.push_back(Payload(i, 1 + (i * 1237) % 9000));
  for (const auto& p : sent) ASSERT_TRUE(batch.Add(p, to));
  EXPECT_TRUE(batch.full());
  const SendResult result = sender.Send(batch);
  EXPECT_EQ(result.sent, kCount) << ErrnoText(result.error);
  EXPECT_EQ(result.not_sent, 0u);
  EXPECT_EQ(result.error, 0);

  ReceiveBatch slots(16);
  std::vector<Endpoint> senders;
  const uint64_t before = MonotonicNowNs();
  const auto got = ReceiveAll(receiver, slots, kCount, &senders);
  ASSERT_EQ(got.size(), kCount);
  for (size_t i = 0; i < kCount; ++i) {
    EXPECT_EQ(got[i], sent[i]) << "datagram " << i;
    EXPECT_EQ(senders[i], sender.LocalEndpoint()) << "datagram " << i;
  }
  // The last call's stamps: monotonic clock, after the send; the kernel stamp is present.
  ASSERT_GT(slots.size(), 0u);
  EXPECT_GE(slots[0].receive_time_ns, before);
  EXPECT_LE(slots[0].receive_time_ns, MonotonicNowNs());
  EXPECT_GT(slots[0].kernel_realtime_ns, 0u);
  EXPECT_FALSE(slots[0].truncated);
}

TEST(UdpSocket, Ipv6LoopbackRoundTrip) {
  Result<UdpSocket> receiver = UdpSocket::Bind(Endpoint::LoopbackV6(0));
  if (!receiver.ok()) GTEST_SKIP() << "IPv6 loopback [::1] is unavailable on this machine: " << receiver.message();
  UdpSocket sender = BindOrFail(Endpoint::LoopbackV6(0));
  const Endpoint to = receiver->LocalEndpoint();
  EXPECT_TRUE(to.is_v6());
  EXPECT_NE(to.port(), 0);
  const std::vector<uint8_t> one = Payload(1, 100), two = Payload(2, 3000);
  SendBatch batch(2);
  ASSERT_TRUE(batch.Add(one, to));
  ASSERT_TRUE(batch.Add(two, to));
  EXPECT_EQ(sender.Send(batch).sent, 2u);
  ReceiveBatch slots(4);
  std::vector<Endpoint> senders;
  const auto got = ReceiveAll(*receiver, slots, 2, &senders);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0], one);
  EXPECT_EQ(got[1], two);
  EXPECT_EQ(senders[0], sender.LocalEndpoint());
  EXPECT_EQ(senders[0].ToString(), "[::1]:" + std::to_string(sender.LocalEndpoint().port()));
}

TEST(UdpSocket, FlagsDatagramLargerThanSlot) {
  UdpSocket receiver = BindOrFail(Endpoint::LoopbackV4(0));
  UdpSocket sender = BindOrFail(Endpoint::LoopbackV4(0));
  const std::vector<uint8_t> big = Payload(7, 1000), small = Payload(8, 100);
  ASSERT_EQ(sender.SendTo(big, receiver.LocalEndpoint()), 0);
  ASSERT_EQ(sender.SendTo(small, receiver.LocalEndpoint()), 0);
  ReceiveBatch slots(4, 256);
  EXPECT_EQ(slots.slot_capacity(), 256u);
  std::vector<std::vector<uint8_t>> got;
  std::vector<bool> truncated;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (got.size() < 2 && std::chrono::steady_clock::now() < deadline) {
    pollfd p{receiver.fd(), POLLIN, 0};
    ::poll(&p, 1, 10);
    ASSERT_GE(receiver.Receive(slots), 0);
    for (const ReceivedDatagram& d : slots.datagrams()) {
      got.emplace_back(d.bytes.begin(), d.bytes.end());
      truncated.push_back(d.truncated);
    }
  }
  ASSERT_EQ(got.size(), 2u);
  EXPECT_TRUE(truncated[0]);
  EXPECT_EQ(got[0], std::vector<uint8_t>(big.begin(), big.begin() + 256));
  EXPECT_FALSE(truncated[1]);
  EXPECT_EQ(got[1], small);
}

TEST(UdpSocket, ReceivesEmptyDatagram) {
  UdpSocket receiver = BindOrFail(Endpoint::LoopbackV4(0));
  UdpSocket sender = BindOrFail(Endpoint::LoopbackV4(0));
  ASSERT_EQ(sender.SendTo({}, receiver.LocalEndpoint()), 0);
  ReceiveBatch slots(2);
  std::vector<Endpoint> senders;
  const auto got = ReceiveAll(receiver, slots, 1, &senders);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0].empty());
  EXPECT_EQ(senders[0], sender.LocalEndpoint());
  EXPECT_FALSE(slots[0].truncated);
}

TEST(UdpSocket, EmptySocketReturnsZeroWithoutBlocking) {
  // A blocking socket: Receive must still return at once, as recvmmsg gets MSG_DONTWAIT.
  UdpSocket socket = BindOrFail(Endpoint::LoopbackV4(0), SocketOptions{.nonblocking = false});
  ReceiveBatch slots(8);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(socket.Receive(slots), 0);
  EXPECT_EQ(socket.Receive(slots), 0);
  EXPECT_EQ(slots.size(), 0u);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(100));
}

TEST(UdpSocket, SlotsAreCacheLineAligned) {
  UdpSocket receiver = BindOrFail(Endpoint::LoopbackV4(0));
  UdpSocket sender = BindOrFail(Endpoint::LoopbackV4(0));
  for (size_t i = 0; i < 3; ++i) ASSERT_EQ(sender.SendTo(Payload(i, 10), receiver.LocalEndpoint()), 0);
  ReceiveBatch slots(3, 100);  // a capacity that is not a multiple of 64
  size_t seen = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (seen < 3 && std::chrono::steady_clock::now() < deadline) {
    pollfd p{receiver.fd(), POLLIN, 0};
    ::poll(&p, 1, 10);
    ASSERT_GE(receiver.Receive(slots), 0);
    for (const ReceivedDatagram& d : slots.datagrams()) {
      EXPECT_EQ(reinterpret_cast<uintptr_t>(d.bytes.data()) % 64, 0u);
      ++seen;
    }
  }
  EXPECT_EQ(seen, 3u);
}

TEST(SendBatch, RefusesWhenFullAndClears) {
  const std::vector<uint8_t> p = Payload(0, 4);
  SendBatch batch(2);
  EXPECT_EQ(batch.capacity(), 2u);
  EXPECT_TRUE(batch.Add(p, Endpoint::LoopbackV4(9)));
  EXPECT_TRUE(batch.Add(p, Endpoint::LoopbackV4(9)));
  EXPECT_FALSE(batch.Add(p, Endpoint::LoopbackV4(9)));
  EXPECT_EQ(batch.size(), 2u);
  batch.Clear();
  EXPECT_EQ(batch.size(), 0u);
  EXPECT_TRUE(batch.Add(p, Endpoint::LoopbackV4(9)));
}

TEST(SendBatch, SkipsOnlyTheDatagramThatFails) {
  UdpSocket receiver = BindOrFail(Endpoint::LoopbackV4(0));
  UdpSocket sender = BindOrFail(Endpoint::LoopbackV4(0));
  const std::vector<uint8_t> a = Payload(1, 10), b = Payload(2, 20);
  SendBatch batch(3);
  ASSERT_TRUE(batch.Add(a, receiver.LocalEndpoint()));
  ASSERT_TRUE(batch.Add(a, Endpoint::LoopbackV6(receiver.LocalEndpoint().port())));  // wrong family
  ASSERT_TRUE(batch.Add(b, receiver.LocalEndpoint()));
  const SendResult result = sender.Send(batch);
  EXPECT_EQ(result.sent, 2u);
  EXPECT_EQ(result.not_sent, 1u);
  EXPECT_NE(result.error, 0);
  // Which ones went, not only how many: the first and the third.
  EXPECT_TRUE(batch.sent(0));
  EXPECT_FALSE(batch.sent(1));
  EXPECT_TRUE(batch.sent(2));
  ReceiveBatch slots(4);
  const auto got = ReceiveAll(receiver, slots, 2);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0], a);
  EXPECT_EQ(got[1], b);
}

TEST(UdpSocket, ConnectedSendReachesThePeer) {
  UdpSocket receiver = BindOrFail(Endpoint::LoopbackV4(0));
  UdpSocket sender = BindOrFail(Endpoint::LoopbackV4(0));
  ASSERT_TRUE(sender.Connect(receiver.LocalEndpoint()).ok());
  const std::vector<uint8_t> a = Payload(3, 33);
  ASSERT_EQ(sender.Send(a), 0);
  ReceiveBatch slots(2);
  const auto got = ReceiveAll(receiver, slots, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], a);
}

TEST(ArrivalMonotonicNs, UsesTheKernelStampAndNeverTheFuture) {
  ReceivedDatagram d;
  d.receive_time_ns = 5'000'000;
  EXPECT_EQ(ArrivalMonotonicNs(d, 1'000'000'000), 5'000'000u);  // no kernel stamp: the read time
  d.kernel_realtime_ns = 1'004'000'000;
  EXPECT_EQ(ArrivalMonotonicNs(d, 1'000'000'000), 4'000'000u);
  d.kernel_realtime_ns = 1'006'000'000;  // after the read: a clock step, not an arrival
  EXPECT_EQ(ArrivalMonotonicNs(d, 1'000'000'000), 5'000'000u);
  d.kernel_realtime_ns = 999'000'000;  // before the monotonic clock's start
  EXPECT_EQ(ArrivalMonotonicNs(d, 1'000'000'000), 5'000'000u);

  timespec realtime{};
  clock_gettime(CLOCK_REALTIME, &realtime);
  const int64_t offset = static_cast<int64_t>(realtime.tv_sec) * 1'000'000'000 + realtime.tv_nsec -
                         static_cast<int64_t>(MonotonicNowNs());
  EXPECT_NEAR(static_cast<double>(RealtimeMinusMonotonicNs()), static_cast<double>(offset), 1e6);
}

// A try interrupted between its first monotonic read and the realtime read would put the offset 5 us
// too high (every arrival converted with it 5 us early); the narrowest try is the one kept, whether it
// comes first or last and whatever offset the others give.
std::vector<int64_t> scripted_reads;
size_t next_read = 0;
int64_t ScriptedRead(clockid_t) { return scripted_reads.at(next_read++); }

TEST(RealtimeMinusMonotonicNs, KeepsTheTryWhoseReadsWereClosest) {
  // Each try: monotonic, realtime, monotonic. Realtime is monotonic + 1e9 throughout; `late` is how
  // long after the first read the realtime read came, `window` how far apart the monotonic reads are.
  const auto script = [](std::vector<std::pair<int64_t, int64_t>> tries) {
    scripted_reads.clear();
    next_read = 0;
    int64_t at = 1'000;
    for (auto [window, late] : tries) {
      scripted_reads.insert(scripted_reads.end(), {at, 1'000'000'000 + at + late, at + window});
      at += 100'000;
    }
  };
  static_assert(kOffsetReads == 8);
  // The narrowest (800 ns, read at its middle: exact) fourth; the others wider and off either way.
  script({{10'000, 10'000}, {2'000, 0}, {3'000, 2'900}, {800, 400}, {5'000, 500}, {1'200, 1'100}, {4'000, 0}, {900, 800}});
  EXPECT_EQ(RealtimeMinusMonotonicNs(ScriptedRead), 1'000'000'000);
  EXPECT_EQ(next_read, 3u * kOffsetReads) << "no try was close enough to stop early";
  // The narrowest last, after one that is nearly as narrow but read late.
  script({{9'000, 0}, {700, 690}, {3'000, 2'900}, {4'000, 0}, {5'000, 500}, {1'200, 1'100}, {4'000, 0}, {600, 300}});
  EXPECT_EQ(RealtimeMinusMonotonicNs(ScriptedRead), 1'000'000'000);
  // A close pair ends the search at once.
  script({{200, 100}});
  EXPECT_EQ(RealtimeMinusMonotonicNs(ScriptedRead), 1'000'000'000);
  EXPECT_EQ(next_read, 3u);
}

// Datagrams that wait in the socket come out of one Receive with one read time; their kernel stamps
// still tell them apart, 2 ms apart as sent.
TEST(UdpSocket, KernelStampsSeparateTheDatagramsOfOneBatch) {
  UdpSocket receiver = BindOrFail(Endpoint::LoopbackV4(0));
  UdpSocket sender = BindOrFail(Endpoint::LoopbackV4(0));
  ASSERT_TRUE(sender.Connect(receiver.LocalEndpoint()).ok());
  for (size_t i = 0; i < 4; ++i) {
    ASSERT_EQ(sender.Send(Payload(i, 16)), 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ReceiveBatch slots(8);
  ASSERT_EQ(receiver.Receive(slots), 4);
  const int64_t offset = RealtimeMinusMonotonicNs();
  uint64_t previous = 0;
  for (const ReceivedDatagram& d : slots.datagrams()) {
    ASSERT_NE(d.kernel_realtime_ns, 0u);
    EXPECT_EQ(d.receive_time_ns, slots.datagrams()[0].receive_time_ns);
    const uint64_t arrival = ArrivalMonotonicNs(d, offset);
    EXPECT_LE(arrival, d.receive_time_ns);
    if (previous != 0) {
      EXPECT_GE(arrival - previous, 1'500'000u);  // slept 2 ms between sends
    }
    previous = arrival;
  }
}

}  // namespace
}  // namespace animera::net
