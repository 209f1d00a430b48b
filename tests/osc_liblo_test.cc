// SPDX-License-Identifier: MIT
// The OSC codec against liblo over loopback UDP (tests/osc/liblo_peer.py, run with /usr/bin/python3,
// osc_harness.h): liblo decodes our writer, and our reader decodes liblo.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "osc_harness.h"
#include "python_peer.h"

#ifndef ANIMERA_TEST_SOURCE_DIR
#error "define ANIMERA_TEST_SOURCE_DIR as the tests directory (it holds osc/liblo_peer.py)"
#endif

extern char** environ;

namespace animera::osc {
namespace {

using namespace harness;
using Clock = std::chrono::steady_clock;

// ---- Cross-check with liblo

const std::string kPeerScript = ANIMERA_TEST_SOURCE_DIR "/osc/liblo_peer.py";
constexpr auto kPeerTimeout = std::chrono::seconds(5);

class LoopbackSocket {
 public:
  LoopbackSocket() : fd_(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0)) {
    const sockaddr_in local = Address(0);
    bound_ = fd_ >= 0 && ::bind(fd_, reinterpret_cast<const sockaddr*>(&local), sizeof local) == 0;
  }
  ~LoopbackSocket() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool bound() const { return bound_; }

  uint16_t port() const {
    sockaddr_in local{};
    socklen_t size = sizeof local;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&local), &size);
    return ntohs(local.sin_port);
  }

  bool SendTo(uint16_t port, std::span<const uint8_t> bytes) const {
    const sockaddr_in to = Address(port);
    return ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to) ==
           static_cast<ssize_t>(bytes.size());
  }

  std::optional<std::vector<uint8_t>> Receive(Clock::time_point deadline) const {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    pollfd p{fd_, POLLIN, 0};
    if (left <= 0 || ::poll(&p, 1, static_cast<int>(left)) <= 0) return std::nullopt;
    std::vector<uint8_t> bytes(65536);
    const ssize_t n = ::recv(fd_, bytes.data(), bytes.size(), 0);
    if (n < 0) return std::nullopt;
    bytes.resize(static_cast<size_t>(n));
    return bytes;
  }

 private:
  static sockaddr_in Address(uint16_t port) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return a;
  }

  int fd_;
  bool bound_ = false;
};

TEST(OscLiblo, LibloDecodesOurWriter) {
  ASSERT_TRUE(test::PythonPeerAvailable(kPeerScript));
  test::PythonPeer peer(kPeerScript, {"receive"});
  ASSERT_TRUE(peer.started()) << "cannot run " << test::kSystemPython << ": " << peer.error();
  const auto deadline = Clock::now() + kPeerTimeout;
  const std::optional<std::string> hello = peer.ReadLine(deadline);
  ASSERT_TRUE(hello.has_value()) << "the liblo peer printed nothing in time (its stderr is above)";
  unsigned port = 0;
  ASSERT_EQ(std::sscanf(hello->c_str(), "{\"port\":%u}", &port), 1) << "the liblo peer said: " << *hello;

  std::vector<std::vector<uint8_t>> datagrams;
  auto write = [&](auto&& build) {
    std::vector<uint8_t> buffer(1200);
    Writer w(buffer);
    build(w);
    ASSERT_FALSE(w.overflowed());
    datagrams.emplace_back(w.bytes().begin(), w.bytes().end());
  };
  write([](Writer& w) {
    w.BeginMessage("/VMC/Ext/Bone/Pos", "sfffffff");
    w.AddString("Hips");
    for (const float f : {0.5f, -1.25f, 2.0f, 0.0f, 0.0f, -0.5f, 1.0f}) w.AddFloat(f);
    w.EndMessage();
  });
  write([](Writer& w) {
    const uint8_t blob[] = {1, 2, 3};
    w.BeginMessage("/all", "ifsbhtdScTFNIm");
    w.AddInt(-7);
    w.AddFloat(3.5f);
    w.AddString("text");
    w.AddBlob(blob);
    w.AddInt64((int64_t{1} << 40) + 5);
    w.AddTimeTag(Seconds(7, 0x40000000));
    w.AddDouble(0.1);
    w.AddSymbol("sym");
    w.AddChar('A');
    w.AddMidi(0x01903c7f);
    w.EndMessage();
  });
  write([](Writer& w) {
    w.BeginBundle(Seconds(100, 0x80000000));
    w.BeginMessage("/a", "s");
    w.AddString("hello");
    w.EndMessage();
    w.BeginBundle(Seconds(200, 0x40000000));
    w.BeginMessage("/b", "f");
    w.AddFloat(3.5f);
    w.EndMessage();
    w.BeginMessage("/c", "i");
    w.AddInt(42);
    w.EndMessage();
    w.EndBundle();
    w.BeginMessage("/d", "d");
    w.AddDouble(0.125);
    w.EndMessage();
    w.EndBundle();
  });
  write([](Writer& w) {
    w.BeginMessage("/end", "");
    w.EndMessage();
  });
  LoopbackSocket socket;
  ASSERT_TRUE(socket.bound());
  for (const std::vector<uint8_t>& d : datagrams) ASSERT_TRUE(socket.SendTo(static_cast<uint16_t>(port), d));

  std::vector<std::string> lines;
  while (std::optional<std::string> line = peer.ReadLine(deadline)) lines.push_back(*line);
  auto message = [](const std::string& address, const std::string& types, const std::string& args) {
    return "{\"address\":\"" + address + "\",\"types\":\"" + types + "\",\"args\":[" + args + "]}";
  };
  auto begin = [](TimeTag t) { return "{\"bundle\":\"begin\",\"time\":" + std::to_string(t) + "}"; };
  const std::string end = "{\"bundle\":\"end\"}";
  EXPECT_EQ(lines, (std::vector<std::string>{
                       message("/VMC/Ext/Bone/Pos", "sfffffff", "\"Hips\",0.5,-1.25,2,0,0,-0.5,1"),
                       message("/all", "ifsbhtdScTFNIm",
                               "-7,3.5,\"text\",[1,2,3],1099511627781,31138512896,0.10000000000000001,\"sym\","
                               "\"A\",true,false,null,\"inf\",[1,144,60,127]"),
                       begin(Seconds(100, 0x80000000)),
                       message("/a", "s", "\"hello\""),
                       begin(Seconds(200, 0x40000000)),
                       message("/b", "f", "3.5"),
                       message("/c", "i", "42"),
                       end,
                       message("/d", "d", "0.125"),
                       end,
                       message("/end", "", ""),
                   }));
}

TEST(OscLiblo, ReaderDecodesLiblo) {
  ASSERT_TRUE(test::PythonPeerAvailable(kPeerScript));
  LoopbackSocket socket;
  ASSERT_TRUE(socket.bound());
  test::PythonPeer peer(kPeerScript, {"send", std::to_string(socket.port())});
  ASSERT_TRUE(peer.started()) << "cannot run " << test::kSystemPython << ": " << peer.error();
  const auto deadline = Clock::now() + kPeerTimeout;
  const std::optional<std::string> done = peer.ReadLine(deadline);
  ASSERT_TRUE(done.has_value()) << "the liblo peer printed nothing in time (its stderr is above)";
  unsigned sent = 0;
  ASSERT_EQ(std::sscanf(done->c_str(), "{\"sent\":%u}", &sent), 1) << "the liblo peer said: " << *done;

  std::vector<std::string> lines;
  for (unsigned i = 0; i < sent; ++i) {
    const std::optional<std::vector<uint8_t>> datagram = socket.Receive(deadline);
    ASSERT_TRUE(datagram.has_value()) << "received " << i << " of " << sent << " datagrams";
    const Decoded d = Decode(*datagram);
    EXPECT_TRUE(d.status.ok()) << "datagram " << i << ": " << ReadResultDescription(d.status.result) << " at "
                               << d.status.offset;
    lines.insert(lines.end(), d.lines.begin(), d.lines.end());
  }
  EXPECT_EQ(lines, (std::vector<std::string>{
                       Line(kImmediately, "/VMC/Ext/Bone/Pos", "sfffffff", "\"Hips\",0.5,-1.25,2,0,0,-0.5,1"),
                       Line(kImmediately, "/all", "ifsbhtdScTFNIm",
                            "-7,3.5,\"text\",[1,2,3],1099511627781,31138512896,0.10000000000000001,\"sym\","
                            "\"A\",true,false,null,\"inf\",[1,144,60,127]"),
                       Line(Seconds(100, 0x80000000), "/x", "i", "1"),
                       Line(Seconds(100, 0x80000000), "/y", "s", "\"two\""),
                       Line(0, "/z", "f", "3"),  // pyliblo's Bundle() default time tag
                   }));
}

}  // namespace
}  // namespace animera::osc
