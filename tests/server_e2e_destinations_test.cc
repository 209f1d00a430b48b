// SPDX-License-Identifier: MIT
//
// The server's destinations over real loopback sockets (server_e2e_harness.h): frames without
// subscribing, any address whatever the subscriber sockets, each destination's socket bound where the
// destination is, and a refused datagram counted for its own destination.
#include <dirent.h>
#include <poll.h>
#include <unistd.h>

#include <fstream>
#include <set>
#include <sstream>

#include "client/sender.h"
#include "net/udp_socket.h"
#include "protocols/native/messages.h"
#include "protocols/registry/output_formats.h"
#include "server/server.h"
#include "server_e2e_harness.h"

namespace animera {
namespace {

using namespace server_e2e_harness;
using namespace std::chrono_literals;

TEST(ServerEndToEnd, StaticDestinationReceivesFramesWithoutSubscribing) {
  Result<net::UdpSocket> receiver = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), {.nonblocking = false});
  ASSERT_TRUE(receiver.ok());
  server::ServerConfig config = server::DefaultServerConfig();
  config.destinations.push_back({receiver->LocalEndpoint(), "mocap", "humanik", {}, FindOutputFormat("native").value(), {}});
  RunningServer server(config);
  const Skeleton cmu = Builtin("cmu.bvh");
  Result<client::Sender> sender = client::Sender::Open(server.ingress(), "mocap");
  ASSERT_TRUE(sender.ok());
  ASSERT_TRUE(sender->Announce(cmu).ok());
  std::this_thread::sleep_for(50ms);  // the rig builds when the skeleton arrives
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  ASSERT_TRUE(sender->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
  net::ReceiveBatch batch(4);
  pollfd p{receiver->fd(), POLLIN, 0};
  ASSERT_EQ(poll(&p, 1, 2000), 1) << "no frame at the destination";
  ASSERT_EQ(receiver->Receive(batch), 1);
  ASSERT_EQ(native::Inspect(batch[0].bytes).kind, native::MessageKind::kTargetFrame);
  const fb::TargetFrame* frame = fb::GetTargetFrame(batch[0].bytes.data());
  EXPECT_EQ(frame->rotations()->size(), 22u);
  EXPECT_EQ(frame->sequence(), 1u);
}

// A destination leaves from a socket of its own, bound where the kernel routes to it from: an IPv6 receiver
// gets VMC while every subscriber socket is IPv4 loopback.
TEST(ServerEndToEnd, DestinationsReachAnyAddressWhateverTheSubscriberSockets) {
  Result<net::UdpSocket> receiver = net::UdpSocket::Bind(net::Endpoint::LoopbackV6(0), {.nonblocking = false});
  if (!receiver.ok()) GTEST_SKIP() << "no IPv6 loopback on this machine: " << receiver.message();
  server::ServerConfig config = server::DefaultServerConfig();
  config.destinations.push_back({receiver->LocalEndpoint(), "mocap", "unity", {}, FindOutputFormat("vmc").value(), {}});
  RunningServer server(config);  // subscriber sockets: 127.0.0.1 only
  const Skeleton cmu = Builtin("cmu.bvh");
  Result<client::Sender> sender = client::Sender::Open(server.ingress(), "mocap");
  ASSERT_TRUE(sender.ok());
  ASSERT_TRUE(sender->Announce(cmu).ok());
  // The retarget builds when the skeleton arrives, and frames before it is built are not sent: one
  // frame every 20 ms until the first VMC comes (a slow build, under the sanitizers, takes longer).
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  net::ReceiveBatch batch(8);
  pollfd p{receiver->fd(), POLLIN, 0};
  int ready = 0;
  for (int i = 0; i < 100 && ready == 0; ++i) {
    ASSERT_TRUE(sender->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
    ready = poll(&p, 1, 20);
  }
  ASSERT_EQ(ready, 1) << "no VMC at the IPv6 destination";
  ASSERT_GE(receiver->Receive(batch), 1);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(batch[0].bytes.data()), 7), "#bundle");
}

// The UDP addresses this process's sockets are bound to, read from /proc (the kernel's own account).
std::vector<std::string> BoundUdpAddresses() {
  std::set<std::string> inodes;
  if (DIR* fds = opendir("/proc/self/fd")) {
    while (const dirent* e = readdir(fds)) {
      char target[64] = {};
      const std::string link = std::string("/proc/self/fd/") + e->d_name;
      const ssize_t n = readlink(link.c_str(), target, sizeof target - 1);
      const std::string_view t(target, n > 0 ? static_cast<size_t>(n) : 0);
      if (t.starts_with("socket:[")) inodes.insert(std::string(t.substr(8, t.size() - 9)));
    }
    closedir(fds);
  }
  std::vector<std::string> bound;
  for (const char* table : {"/proc/self/net/udp", "/proc/self/net/udp6"}) {
    std::ifstream in(table);
    std::string line;
    std::getline(in, line);  // the header
    while (std::getline(in, line)) {
      std::istringstream fields(line);
      std::string slot, local, remote, state, queues, timer, retransmits, uid, timeout, inode;
      fields >> slot >> local >> remote >> state >> queues >> timer >> retransmits >> uid >> timeout >> inode;
      if (inodes.count(inode) != 0) bound.push_back(local);  // hex address:port
    }
  }
  return bound;
}

bool IsWildcard(const std::string& hex_address) {
  const std::string host = hex_address.substr(0, hex_address.find(':'));
  return host.find_first_not_of('0') == std::string::npos;
}

// A server kept on loopback, with destinations on loopback, opens no UDP port beyond it: each
// destination's socket is bound where the kernel routes to it from, not to 0.0.0.0 or ::.
TEST(ServerEndToEnd, DestinationSocketsAreBoundWhereTheDestinationsAre) {
  Result<net::UdpSocket> receiver = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), {.nonblocking = false});
  ASSERT_TRUE(receiver.ok());
  Result<net::UdpSocket> receiver6 = net::UdpSocket::Bind(net::Endpoint::LoopbackV6(0), {.nonblocking = false});
  server::ServerConfig config = server::DefaultServerConfig();
  config.destinations.push_back({receiver->LocalEndpoint(), "mocap", "humanik", {}, FindOutputFormat("native").value(), {}});
  if (receiver6) config.destinations.push_back({receiver6->LocalEndpoint(), "mocap", "unity", {}, FindOutputFormat("vmc").value(), {}});
  RunningServer server(config);
  const std::vector<std::string> bound = BoundUdpAddresses();
  ASSERT_GE(bound.size(), 3u) << "the receivers' and the server's sockets are listed";
  for (const std::string& address : bound) EXPECT_FALSE(IsWildcard(address)) << "a UDP socket bound to every interface: " << address;

  // And frames still reach both.
  const Skeleton cmu = Builtin("cmu.bvh");
  Result<client::Sender> sender = client::Sender::Open(server.ingress(), "mocap");
  ASSERT_TRUE(sender.ok());
  ASSERT_TRUE(sender->Announce(cmu).ok());
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  for (net::UdpSocket* r : {&*receiver, receiver6 ? &*receiver6 : nullptr}) {
    if (r == nullptr) continue;
    pollfd p{r->fd(), POLLIN, 0};
    int ready = 0;
    for (int i = 0; i < 100 && ready == 0; ++i) {
      ASSERT_TRUE(sender->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
      ready = poll(&p, 1, 20);
    }
    EXPECT_EQ(ready, 1) << "no frame at " << r->LocalEndpoint().ToString();
  }
}

// Datagrams the kernel refuses in the middle of a send batch (a broadcast address without
// SO_BROADCAST) cost their destination its frame and no other: the counts follow each datagram.
TEST(ServerEndToEnd, ARefusedDatagramIsCountedForItsOwnDestination) {
  Result<net::UdpSocket> receiver = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), {.nonblocking = false});
  ASSERT_TRUE(receiver.ok());
  server::ServerConfig config = server::DefaultServerConfig();
  // The refused one first, and in VMC: four datagrams of one frame, all refused, ahead of the good one.
  config.destinations.push_back({net::Endpoint::Parse("255.255.255.255:9").value(), "mocap", "unity", {}, FindOutputFormat("vmc").value(), {}});
  config.destinations.push_back({receiver->LocalEndpoint(), "mocap", "humanik", {}, FindOutputFormat("native").value(), {}});
  RunningServer server(config);
  const Skeleton cmu = Builtin("cmu.bvh");
  Result<client::Sender> sender = client::Sender::Open(server.ingress(), "mocap");
  ASSERT_TRUE(sender.ok());
  ASSERT_TRUE(sender->Announce(cmu).ok());
  std::this_thread::sleep_for(100ms);  // the retarget builds when the skeleton arrives
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  constexpr int kFrames = 5;
  net::ReceiveBatch batch(8);
  int received = 0;
  for (int i = 0; i < kFrames; ++i) {
    ASSERT_TRUE(sender->SendFrame(pose, Vec3(0), net::MonotonicNowNs()).ok());
    pollfd p{receiver->fd(), POLLIN, 0};
    if (poll(&p, 1, 1000) == 1) received += receiver->Receive(batch);
  }
  EXPECT_EQ(received, kFrames) << "the good destination gets every frame";
  std::this_thread::sleep_for(150ms);  // a stats interval
  const StatsInfo stats = server.get().LatestStats();
  uint64_t refused = 0;
  for (const auto& [reason, count] : stats.drops) refused += reason == "send" ? count : 0;
  EXPECT_EQ(stats.frames_out, static_cast<uint64_t>(kFrames)) << "only the good destination's frames went out";
  EXPECT_EQ(refused, static_cast<uint64_t>(kFrames)) << "one refused frame per source frame, the broadcast one";
}

}  // namespace
}  // namespace animera
