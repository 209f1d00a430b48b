// SPDX-License-Identifier: MIT
//
// For the viewer tests (viewer_*_test.cc): built-in characters, a reference for world positions in the
// display frame, a TCP/WebSocket connection to the viewer, and a running server with a viewer on it and a
// source sending one fixed pose.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "client/sender.h"
#include "io/formats.h"
#include "server/server.h"
#include "test_support.h"
#include "viewer/view_model.h"
#include "viewer/viewer.h"

namespace animera::viewer::harness {

using namespace std::chrono_literals;
using nlohmann::json;

inline Skeleton Builtin(const std::string& file) { return std::move(LoadCharacter(test::BuiltinCharacter(file), SkeletonOnly()).value().skeleton); }

// World positions by another route: rig/skeleton.h's double-precision ComputeRestPose on the pose's
// local rotations, carried into the display frame by the conversion matrix.
inline std::vector<glm::dvec3> ReferencePositions(const Skeleton& skeleton, std::span<const Quat> local, int root_joint, Vec3 root) {
  SkeletonBuilder builder(skeleton.name());
  builder.SetAxes(skeleton.axes());
  for (size_t j = 0; j < skeleton.size(); ++j) {
    Joint joint = skeleton[j];
    if (static_cast<int>(j) == root_joint) joint.offset = root;
    builder.Add(joint);
  }
  const Skeleton moved = builder.Build().value();
  std::vector<glm::dquat> rotations;
  for (const Quat& q : local) rotations.push_back(ToGlmD(q));
  const RestPose pose = ComputeRestPose(moved, rotations);
  const glm::dmat3 m = ConversionMatrix(skeleton.axes(), kDisplayAxes);
  std::vector<glm::dvec3> out;
  for (const glm::dvec3& p : pose.world_position) out.push_back(m * p);
  return out;
}

inline std::vector<Quat> SomePose(size_t joints) {
  std::vector<Quat> pose;
  for (size_t j = 0; j < joints; ++j) {
    const double a = 0.1 + 0.05 * static_cast<double>(j);
    pose.push_back(FromGlm(glm::angleAxis(a, glm::normalize(glm::dvec3(1, 2 + static_cast<double>(j % 3), 0.5)))));
  }
  return pose;
}

// A TCP connection to the viewer, speaking just enough HTTP and WebSocket (RFC 6455) for the tests.
class Connection {
 public:
  explicit Connection(const net::Endpoint& to, int receive_buffer = 0) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    if (receive_buffer > 0) setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof receive_buffer);
    timeval timeout{5, 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    connected_ = connect(fd_, to.sockaddr_ptr(), to.sockaddr_length()) == 0;
    host_ = to.ToString();
  }
  ~Connection() { close(fd_); }
  bool connected() const { return connected_; }
  void SetHost(std::string host) { host_ = std::move(host); }

  // Sends a request; returns the response's head (status line and headers), leaving the body buffered.
  std::string Request(const std::string& request) {
    const std::string full = request + "Host: " + host_ + "\r\n\r\n";
    if (send(fd_, full.data(), full.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(full.size())) return {};
    while (buffer_.find("\r\n\r\n") == std::string::npos) {
      if (!Fill()) return {};
    }
    const size_t end = buffer_.find("\r\n\r\n");
    std::string head = buffer_.substr(0, end);
    buffer_.erase(0, end + 4);
    return head;
  }
  std::string Get(const std::string& path) { return Request("GET " + path + " HTTP/1.1\r\n"); }
  std::string Body(size_t length) {
    while (buffer_.size() < length) {
      if (!Fill()) break;
    }
    std::string body = buffer_.substr(0, length);
    buffer_.erase(0, std::min(length, buffer_.size()));
    return body;
  }
  bool Upgrade(const std::string& origin = "") {
    const std::string head = Request(
        "GET / HTTP/1.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
        "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: animera-viewer\r\n" +
        (origin.empty() ? std::string() : "Origin: " + origin + "\r\n"));
    return head.find(" 101 ") != std::string::npos;
  }
  // Sends a text message as a browser would: one frame, masked (RFC 6455, 5.3).
  bool Send(std::string_view text) {
    std::string frame = {static_cast<char>(0x81)};
    if (text.size() < 126) {
      frame += static_cast<char>(0x80 | text.size());
    } else {
      frame += static_cast<char>(0x80 | 126);
      frame += static_cast<char>(text.size() >> 8), frame += static_cast<char>(text.size() & 0xFF);
    }
    const char mask[4] = {0x12, 0x34, 0x56, 0x78};
    frame.append(mask, 4);
    for (size_t i = 0; i < text.size(); ++i) frame += static_cast<char>(text[i] ^ mask[i % 4]);
    return send(fd_, frame.data(), frame.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(frame.size());
  }
  // The next text message, parsed; null when the connection ends or times out.
  json Message() {
    std::string payload;
    for (;;) {
      if (!Need(2)) return nullptr;
      const auto b0 = static_cast<uint8_t>(buffer_[0]), b1 = static_cast<uint8_t>(buffer_[1]);
      size_t header = 2, length = b1 & 0x7F;
      if (length == 126 || length == 127) {
        const size_t bytes = length == 126 ? 2 : 8;
        if (!Need(2 + bytes)) return nullptr;
        length = 0;
        for (size_t i = 0; i < bytes; ++i) length = length << 8 | static_cast<uint8_t>(buffer_[2 + i]);
        header += bytes;
      }
      if (!Need(header + length)) return nullptr;
      const std::string data = buffer_.substr(header, length);
      buffer_.erase(0, header + length);
      if ((b0 & 0x0F) == 8) return nullptr;  // close
      payload += data;
      if (b0 & 0x80) return json::parse(payload);
    }
  }
  json Next(const std::string& type) {
    for (json m = Message(); !m.is_null(); m = Message()) {
      if (m["type"] == type) return m;
    }
    return nullptr;
  }

 private:
  bool Fill() {
    char chunk[65536];
    const ssize_t n = recv(fd_, chunk, sizeof chunk, 0);
    if (n <= 0) return false;
    buffer_.append(chunk, static_cast<size_t>(n));
    return true;
  }
  bool Need(size_t n) {
    while (buffer_.size() < n) {
      if (!Fill()) return false;
    }
    return true;
  }
  int fd_ = -1;
  bool connected_ = false;
  std::string host_, buffer_;
};

// A server with a pose board, a viewer on it, a source sending one fixed pose at 100 Hz (so frames keep
// coming and the latest is always that pose) and a HumanIK subscriber.
struct Running {
  std::unique_ptr<server::Server> server;
  std::thread loop;
  std::unique_ptr<Viewer> viewer;
  std::atomic<bool> stop{false};
  std::thread source;
  Skeleton cmu = Builtin("cmu.bvh");
  std::vector<Quat> pose = SomePose(cmu.size());
  Vec3 root{5, 90, -20};

  explicit Running(ViewerOptions options = {}, const std::function<void(server::ServerConfig&)>& configure = {}) {
    server::ServerConfig config = server::DefaultServerConfig();
    config.listeners = server::ServerConfig::EphemeralListeners();
    config.stats_interval_ms = 200;
    if (configure) configure(config);
    server::ServeOptions serve;
    serve.handle_signals = false;
    serve.summary = false;
    serve.pose_board = true;
    server = std::move(server::Server::Start(std::move(config), serve).value());
    loop = std::thread([this] { server->Run(); });
    options.address = net::Endpoint::LoopbackV4(0);
    Result<std::unique_ptr<Viewer>> v = Viewer::Of(*server, options);
    EXPECT_TRUE(v.ok()) << v.message();
    if (v) viewer = std::move(*v);
    source = std::thread([this] {
      client::Sender sender = std::move(client::Sender::Open(server->Bound("ingress")[0], "mocap").value());
      for (uint64_t n = 0; !stop; ++n) {
        if (n % 100 == 0) {
          EXPECT_TRUE(sender.Announce(cmu).ok());
        }
        (void)sender.SendFrame(pose, root, net::MonotonicNowNs());  // a refused send is retried by the next
        std::this_thread::sleep_for(10ms);
      }
    });
  }
  ~Running() {
    stop = true;
    source.join();
    viewer.reset();
    server->Stop();
    loop.join();
  }
};

}  // namespace animera::viewer::harness
