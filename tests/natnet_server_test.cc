// SPDX-License-Identifier: MIT
//
// The NatNet listener through the real server over loopback: the listener as a client of a Motive (a
// socket here, answering with the emulator's replies) sends its requests from its own socket, and a
// listener on a multicast group receives the group's frames.
#include <netinet/in.h>
#include <sys/socket.h>

#include <chrono>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "emulators/natnet.h"
#include "loopback.h"
#include "net/udp_socket.h"
#include "rig/natnet_skeleton.h"
#include "server/config.h"

namespace animera {
namespace {

using namespace std::chrono_literals;

struct Request {
  uint16_t id = 0;
  std::vector<uint8_t> bytes;
  net::Endpoint from;
};

// Motive's command socket: what the listener sends it, and the emulator's answers.
class FakeMotive {
 public:
  FakeMotive()
      : socket_(net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0)).value()),
        brain_(emulators::MakeNatNet(NatNetSkeleton(), {"Performer", 3}).value()),
        batch_(16, 2048) {}
  net::Endpoint address() const { return socket_.LocalEndpoint(); }

  // The next request, waiting up to `timeout`.
  std::optional<Request> Next(std::chrono::milliseconds timeout = 3000ms) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (pending_.empty() && std::chrono::steady_clock::now() < until) {
      if (socket_.Receive(batch_) <= 0) {
        std::this_thread::sleep_for(2ms);
        continue;
      }
      for (const net::ReceivedDatagram& d : batch_.datagrams()) {
        Request r{static_cast<uint16_t>(d.bytes.size() >= 2 ? d.bytes[0] | d.bytes[1] << 8 : 0xFFFF), {d.bytes.begin(), d.bytes.end()}, d.sender};
        pending_.push_back(std::move(r));
      }
    }
    if (pending_.empty()) return std::nullopt;
    Request r = std::move(pending_.front());
    pending_.erase(pending_.begin());
    return r;
  }
  // The next request of kind `id`, the others before it skipped.
  std::optional<Request> NextOf(uint16_t id, std::chrono::milliseconds timeout = 3000ms) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      std::optional<Request> r = Next(std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now()));
      if (r && r->id == id) return r;
    }
    return std::nullopt;
  }
  void Answer(const Request& r) {
    out_.Clear();
    brain_->Answer(r.bytes, out_);
    for (size_t i = 0; i < out_.size(); ++i) EXPECT_EQ(socket_.SendTo(out_[i], r.from), 0);
  }
  void SendFrame(uint64_t index, const net::Endpoint& to, uint16_t params = 0) {
    std::vector<Quat> rest(NatNetSkeleton().size(), kIdentityQuat);
    out_.Clear();
    brain_->Encode({rest, NatNetSkeleton()[0].offset, index, index * 8'333'333}, out_);
    std::vector<uint8_t> frame(out_[0].begin(), out_[0].end());
    frame[frame.size() - 6] = static_cast<uint8_t>(params);  // the frame params, before the end-of-data tag
    EXPECT_EQ(socket_.SendTo(frame, to), 0);
  }

 private:
  net::UdpSocket socket_;
  std::unique_ptr<emulators::Emulator> brain_;
  emulators::Datagrams out_;
  net::ReceiveBatch batch_;
  std::vector<Request> pending_;
};

uint64_t FramesOf(test::RunningServer& server, const std::string& stream) {
  for (const StreamInfo& s : server.get().LatestStats().streams) {
    if (s.name == stream) return s.frames;
  }
  return 0;
}

TEST(NatNetServer, TheListenerIsAClientOfMotiveFromItsOwnSocket) {
  FakeMotive motive;
  server::ServerConfig config = server::DefaultServerConfig();
  ListenerSettings settings;
  settings.options = {{"server", motive.address().ToString()}};
  ASSERT_TRUE(config.Listen("natnet", {"127.0.0.1:0"}, settings).ok());
  test::RunningServer server(std::move(config));
  const net::Endpoint listener = server.get().Bound("natnet").at(0);

  // NAT_CONNECT, from the listener's socket: Motive's replies come back to it.
  const std::optional<Request> connect = motive.Next();
  ASSERT_TRUE(connect.has_value());
  EXPECT_EQ(connect->id, 0);
  EXPECT_EQ(connect->bytes.size(), 4u + 273u);
  EXPECT_EQ(connect->from, listener);
  motive.Answer(*connect);  // NAT_SERVERINFO: NatNet 4.2, unicast
  const std::optional<Request> describe = motive.NextOf(4);
  ASSERT_TRUE(describe.has_value()) << "no NAT_REQUEST_MODELDEF";
  EXPECT_EQ(describe->from, listener);
  motive.Answer(*describe);  // NAT_MODELDEF

  for (uint64_t f = 0; f < 20 && FramesOf(server, "natnet:Performer") < 10; ++f) {
    motive.SendFrame(f, listener);
    std::this_thread::sleep_for(20ms);
  }
  EXPECT_GE(FramesOf(server, "natnet:Performer"), 10u);
  // Unicast: keep-alives, about one a second.
  const std::optional<Request> keep_alive = motive.NextOf(10, 2500ms);
  ASSERT_TRUE(keep_alive.has_value()) << "no NAT_KEEPALIVE";
  EXPECT_EQ(keep_alive->from, listener);
  // A frame saying the tracked models changed: the definitions are asked for again.
  motive.SendFrame(100, listener, 0x02);
  const std::optional<Request> again = motive.NextOf(4, 1000ms);
  EXPECT_TRUE(again.has_value()) << "no NAT_REQUEST_MODELDEF after the models changed";
}

TEST(NatNetServer, AMulticastListenerJoinsItsGroup) {
  const net::Endpoint group = net::Endpoint::Parse("239.255.42.99:0").value();
  {
    // The kernel may refuse multicast on loopback: then there is nothing here to test.
    net::UdpSocket probe = net::UdpSocket::Bind(net::Endpoint::AnyV4(0)).value();
    if (const Status joined = probe.JoinGroup(group); !joined) GTEST_SKIP() << joined.message();
  }
  server::ServerConfig config = server::DefaultServerConfig();
  ASSERT_TRUE(config.Listen("natnet", {"239.255.42.99:0"}).ok());
  test::RunningServer server(std::move(config));
  const uint16_t port = server.get().Bound("natnet").at(0).port();
  ASSERT_NE(port, 0);

  // Motive on this machine, sending to the group through loopback.
  net::UdpSocket sender = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0)).value();
  in_addr loopback{};
  loopback.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::setsockopt(sender.fd(), IPPROTO_IP, IP_MULTICAST_IF, &loopback, sizeof loopback), 0);
  std::unique_ptr<emulators::Emulator> motive = emulators::MakeNatNet(NatNetSkeleton(), {"Performer", 3}).value();
  emulators::Datagrams out;
  motive->Describe(out);
  const net::Endpoint to = group.WithPort(port);
  std::vector<Quat> rest(NatNetSkeleton().size(), kIdentityQuat);
  for (uint64_t f = 0; f < 50 && FramesOf(server, "natnet:Performer") < 10; ++f) {
    if (f % 10 == 0) {
      out.Clear();
      motive->Describe(out);
      ASSERT_EQ(sender.SendTo(out[0], to), 0);
    }
    out.Clear();
    motive->Encode({rest, NatNetSkeleton()[0].offset, f, f * 8'333'333}, out);
    ASSERT_EQ(sender.SendTo(out[0], to), 0);
    std::this_thread::sleep_for(20ms);
  }
  EXPECT_GE(FramesOf(server, "natnet:Performer"), 10u);
}

}  // namespace
}  // namespace animera
