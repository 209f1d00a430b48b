// SPDX-License-Identifier: MIT
//
// The viewer: its model without sockets (kinematics in the display frame, fidelity), and the running
// viewer over real loopback sockets, its WebSocket feed decoded here and compared with the frames the
// server sends a subscriber, its stats with the server's, and its refusals.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "client/sender.h"
#include "client/subscriber.h"
#include "io/bvh.h"
#include "io/formats.h"
#include "kernel/retarget_job.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "server/server.h"
#include "test_support.h"
#include "viewer/connection_caps.h"
#include "viewer/contact_markers.h"
#include "viewer/view_model.h"
#include "viewer/viewer.h"

namespace animera::viewer {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;

Skeleton Builtin(const std::string& file) { return std::move(LoadCharacter(test::BuiltinCharacter(file), SkeletonOnly()).value().skeleton); }

// World positions by another route: rig/skeleton.h's double-precision ComputeRestPose on the pose's
// local rotations, carried into the display frame by the conversion matrix.
std::vector<glm::dvec3> ReferencePositions(const Skeleton& skeleton, std::span<const Quat> local, int root_joint, Vec3 root) {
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

std::vector<Quat> SomePose(size_t joints) {
  std::vector<Quat> pose;
  for (size_t j = 0; j < joints; ++j) {
    const double a = 0.1 + 0.05 * static_cast<double>(j);
    pose.push_back(FromGlm(glm::angleAxis(a, glm::normalize(glm::dvec3(1, 2 + static_cast<double>(j % 3), 0.5)))));
  }
  return pose;
}

TEST(ViewModel, WorldPoseMatchesTheSkeletonsOwnKinematicsInTheDisplayFrame) {
  const Skeleton cmu = Builtin("cmu.bvh");
  const std::vector<Quat> pose = SomePose(cmu.size());
  WorldPose world;
  ComputeWorldPose(cmu, cmu.axes(), pose, 0, Vec3(10, 20, 30), world);
  const std::vector<glm::dvec3> want = ReferencePositions(cmu, pose, 0, Vec3(10, 20, 30));
  ASSERT_EQ(world.positions.size(), cmu.size());
  for (size_t j = 0; j < cmu.size(); ++j) {
    EXPECT_NEAR(glm::distance(glm::dvec3(world.positions[j]), want[j]), 0.0, 1e-5) << cmu[j].name;
  }
  EXPECT_NEAR(world.positions[0].z, 0.30f, 1e-6) << "centimetres become metres";
}

TEST(ViewModel, AZUpMillimetreSkeletonStandsUpInMetres) {
  SkeletonBuilder b("zup");
  b.SetAxes(ParseAxisConvention("up=z,forward=x,hand=right,unit=mm").value());
  b.Add("root", "", Vec3(0.0f));
  b.Add("head", "root", Vec3(0, 0, 1500));
  const Skeleton s = b.Build().value();
  WorldPose world;
  ComputeWorldPose(s, s.axes(), {}, -1, Vec3(0.0f), world);
  EXPECT_NEAR(world.positions[1].x, 0.0f, 1e-6);
  EXPECT_NEAR(world.positions[1].y, 1.5f, 1e-6);
  EXPECT_NEAR(world.positions[1].z, 0.0f, 1e-6);
  // Its own up axis (z) is the display's up (y).
  const auto basis = DisplayBasis(s.axes());
  EXPECT_NEAR(basis[2].y, 1.0f, 1e-6);
}

TEST(ViewModel, FidelityIsTheAngleBetweenBoneDirections) {
  const Skeleton humanik = Builtin("humanik.skel");
  const Retarget same = BuildRetarget(humanik, humanik, AutoJointMap(humanik, humanik)).value();
  const std::vector<MappedBone> bones = MappedBones(humanik, humanik, same.coverage);
  ASSERT_GE(bones.size(), 10u);
  std::vector<Quat> pose(humanik.size());
  for (size_t j = 0; j < humanik.size(); ++j) pose[j] = humanik[j].rest_rotation;
  WorldPose source, target;
  ComputeWorldPose(humanik, humanik.axes(), pose, -1, Vec3(0.0f), source);
  ComputeWorldPose(humanik, humanik.axes(), pose, -1, Vec3(0.0f), target);
  std::vector<std::optional<float>> degrees = BoneAngles(source, target, bones, humanik.size());
  size_t measured = 0;
  for (const auto& d : degrees) {
    if (!d) continue;
    ++measured;
    EXPECT_NEAR(*d, 0.0f, 0.05f);
  }
  EXPECT_EQ(measured, bones.size());
  EXPECT_FALSE(degrees[0].has_value()) << "the hips branch: no one bone";

  // Turn the left forearm 40 degrees about an axis across its bone: its bone alone is 40 degrees off.
  const int forearm = humanik.Find("LeftForeArm");
  const int hand = humanik.Find("LeftHand");
  ASSERT_GE(forearm, 0);
  const glm::dvec3 along = glm::normalize(glm::dvec3(humanik[static_cast<size_t>(hand)].offset));
  const glm::dvec3 across = glm::normalize(glm::cross(along, std::abs(along.y) < 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0)));
  pose[static_cast<size_t>(forearm)] = FromGlm(ToGlmD(pose[static_cast<size_t>(forearm)]) * glm::angleAxis(glm::radians(40.0), across));
  ComputeWorldPose(humanik, humanik.axes(), pose, -1, Vec3(0.0f), target);
  degrees = BoneAngles(source, target, bones, humanik.size());
  ASSERT_TRUE(degrees[static_cast<size_t>(forearm)].has_value());
  EXPECT_NEAR(*degrees[static_cast<size_t>(forearm)], 40.0f, 0.05f);
  for (const char* name : {"LeftArm", "RightForeArm", "Spine", "LeftLeg"}) {
    EXPECT_NEAR(degrees[static_cast<size_t>(humanik.Find(name))].value_or(-1), 0.0f, 0.05f) << name;
  }
}

// A real capture retargeted with rest alignment: the target's bones point where the actor's do (every
// bone that is one bone in both). Without alignment, CMU's rest pose and HumanIK's differ, and it shows.
TEST(ViewModel, FidelityOfARealRetargetIsSmallAndAWrongRestPoseStandsOut) {
  Result<BvhFile> capture = LoadBvh(test::Capture("01_01.bvh"));
  ASSERT_TRUE(capture.ok()) << capture.message();
  const Skeleton& cmu = capture->skeleton;
  const Skeleton humanik = Builtin("humanik.skel");
  RetargetOptions unaligned;
  unaligned.align_rest_pose = false;
  float worst_aligned = 0, worst_unaligned = 0;
  for (const bool align : {true, false}) {
    const Retarget rig = BuildRetarget(cmu, humanik, AutoJointMap(cmu, humanik), align ? RetargetOptions{} : unaligned).value();
    const std::vector<MappedBone> bones = MappedBones(cmu, humanik, rig.coverage);
    ASSERT_GE(bones.size(), 12u);
    std::vector<Quat> out(humanik.size());
    WorldPose source, target;
    for (size_t f = 0; f < capture->motion.frame_count(); f += 50) {
      Vec3 root(0.0f);
      ASSERT_TRUE((RetargetJob{&rig.table, capture->motion.Frame(f), capture->motion.root_positions[f], out, &root}.Run()));
      ComputeWorldPose(cmu, cmu.axes(), capture->motion.Frame(f), 0, capture->motion.root_positions[f], source);
      ComputeWorldPose(humanik, humanik.axes(), out, rig.table.root.target_joint, root, target);
      const auto degrees = BoneAngles(source, target, bones, humanik.size());
      for (const MappedBone& b : bones) {
        // Where the target bone stands for several source bones (the neck: CMU's Neck and Neck1 onto
        // HumanIK's one Neck), the shorter chain departs from the actor's as the skipped joint turns.
        if (cmu[static_cast<size_t>(b.source_child)].parent != b.source_joint) continue;
        const float d = degrees[static_cast<size_t>(b.target_joint)].value_or(0);
        (align ? worst_aligned : worst_unaligned) = std::max(align ? worst_aligned : worst_unaligned, d);
      }
    }
  }
  RecordProperty("worst_aligned_degrees", std::to_string(worst_aligned));
  RecordProperty("worst_unaligned_degrees", std::to_string(worst_unaligned));
  EXPECT_LT(worst_aligned, 6.0f);
  EXPECT_GT(worst_unaligned, 20.0f);
}

TEST(ViewModel, JsonStringsAreEscaped) {
  EXPECT_EQ(JsonString("a\"b\\c\n"), "\"a\\\"b\\\\c\\u000a\"");
  EXPECT_EQ(json::parse(JsonString("joint \"1\"\t")).get<std::string>(), "joint \"1\"\t");
}

TEST(ViewerAddress, PortAloneIsLoopback) {
  EXPECT_EQ(ParseViewerAddress("8080").value(), net::Endpoint::LoopbackV4(8080));
  EXPECT_EQ(ParseViewerAddress("0.0.0.0:9000").value(), net::Endpoint::AnyV4(9000));
  EXPECT_FALSE(ParseViewerAddress("70000").ok());
  EXPECT_FALSE(ParseViewerAddress("nowhere:x").ok());
}

// --- The running viewer ---------------------------------------------------------------------------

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

TEST(Viewer, FeedCarriesTheServersPosesStatsAndCoverage) {
  Running r;
  ASSERT_TRUE(r.viewer);
  SubscriptionRequest request;
  request.stream = "mocap";
  request.character = "humanik";
  Result<client::Subscriber> subscriber = client::Subscriber::Subscribe(r.server->Bound("subscribers")[0], request);
  ASSERT_TRUE(subscriber.ok()) << subscriber.message();
  client::TargetFrame sent;
  ASSERT_TRUE(subscriber->WaitForFrame(0, 3s, sent));

  Connection page(r.viewer->address());
  ASSERT_TRUE(page.Upgrade());
  // The scene that lists the subscription (the first may come before the engine's Tick published it).
  json scene;
  for (int i = 0; i < 200 && (scene.is_null() || scene["targets"].empty()); ++i) scene = page.Next("scene");
  ASSERT_FALSE(scene.is_null());
  ASSERT_EQ(scene["streams"].size(), 1u);
  EXPECT_EQ(scene["streams"][0]["name"], "mocap");
  EXPECT_EQ(scene["streams"][0]["joints"].size(), r.cmu.size());
  ASSERT_EQ(scene["targets"].size(), 1u);
  const json& target = scene["targets"][0];
  EXPECT_EQ(target["character"], "humanik");
  EXPECT_EQ(target["skeleton"], "HumanIK");
  EXPECT_EQ(target["subscriptions"], 1);
  EXPECT_EQ(target["coverage"]["summary"], subscriber->ack().message);
  EXPECT_EQ(target["joints"].get<std::vector<std::string>>(), subscriber->ack().target_joints);

  // A frame with both poses: the source as sent, the target as the subscriber received it.
  json frame;
  for (int i = 0; i < 200 && (frame.is_null() || frame["targets"].empty() || frame["targets"][0]["writes"] == 0); ++i) frame = page.Next("frame");
  ASSERT_FALSE(frame.is_null());
  const json& source = frame["streams"][0];
  const std::vector<glm::dvec3> want_source = ReferencePositions(r.cmu, r.pose, 0, r.root);
  ASSERT_EQ(source["p"].size(), 3 * r.cmu.size());
  for (size_t j = 0; j < r.cmu.size(); ++j) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(source["p"][3 * j + static_cast<size_t>(k)].get<double>(), want_source[j][k], 1e-4) << r.cmu[j].name;
  }
  ASSERT_TRUE(subscriber->Latest(sent));
  const Skeleton humanik = Builtin("humanik.skel");
  const std::vector<glm::dvec3> want_target = ReferencePositions(humanik, sent.rotations, sent.root_joint, sent.root_position);
  const json& got = frame["targets"][0];
  ASSERT_EQ(got["p"].size(), 3 * humanik.size());
  for (size_t j = 0; j < humanik.size(); ++j) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(got["p"][3 * j + static_cast<size_t>(k)].get<double>(), want_target[j][k], 1e-4) << humanik[j].name;
  }
  ASSERT_EQ(got["fidelity"].size(), humanik.size());
  size_t measured = 0;
  for (const json& d : got["fidelity"]) measured += d.is_number();
  EXPECT_GE(measured, 10u);

  // Frames keep coming, each with a later tick.
  const json later = page.Next("frame");
  ASSERT_FALSE(later.is_null());
  EXPECT_GT(later["tick"].get<uint64_t>(), frame["tick"].get<uint64_t>());

  // A stats message is the server's own snapshot: find the one the server holds now.
  bool matched = false;
  for (int i = 0; i < 50 && !matched; ++i) {
    const json stats = page.Next("stats");
    ASSERT_FALSE(stats.is_null());
    const StatsInfo server_stats = r.server->LatestStats();
    if (stats["uptime_ns"].get<uint64_t>() != server_stats.uptime_ns) continue;
    matched = true;
    EXPECT_EQ(stats["frames_in"].get<uint64_t>(), server_stats.frames_in);
    EXPECT_EQ(stats["frames_out"].get<uint64_t>(), server_stats.frames_out);
    EXPECT_EQ(stats["subscribers"].get<uint32_t>(), server_stats.subscribers);
    ASSERT_EQ(stats["latency"].size(), server_stats.latency.size());
    for (size_t l = 0; l < server_stats.latency.size(); ++l) {
      EXPECT_EQ(stats["latency"][l]["stage"], server_stats.latency[l].stage);
      EXPECT_EQ(stats["latency"][l]["p99_ns"].get<uint64_t>(), server_stats.latency[l].p99_ns);
    }
    EXPECT_EQ(stats["drops"].size(), server_stats.drops.size());
  }
  EXPECT_TRUE(matched) << "no stats message equal to the server's snapshot";
  EXPECT_EQ(r.viewer->counters().pages, 1u);
}

// A character is listed by the name the configuration gives it, not by its file's own name (a glTF's
// is often its root node's, "Armature").
TEST(Viewer, TargetsAreListedByTheConfigurationsName) {
  Running r({}, [](server::ServerConfig& config) { config.characters["hero"] = std::make_shared<const Skeleton>(Builtin("humanik.skel")); });
  ASSERT_TRUE(r.viewer);
  SubscriptionRequest request;
  request.stream = "mocap";
  request.character = "hero";
  Result<client::Subscriber> subscriber = client::Subscriber::Subscribe(r.server->Bound("subscribers")[0], request);
  ASSERT_TRUE(subscriber.ok()) << subscriber.message();
  Connection page(r.viewer->address());
  ASSERT_TRUE(page.Upgrade());
  json scene;
  for (int i = 0; i < 200 && (scene.is_null() || scene["targets"].empty()); ++i) scene = page.Next("scene");
  ASSERT_FALSE(scene.is_null());
  ASSERT_EQ(scene["targets"].size(), 1u);
  EXPECT_EQ(scene["targets"][0]["character"], "hero");
  EXPECT_EQ(scene["targets"][0]["skeleton"], "HumanIK");
  EXPECT_EQ(scene["targets"][0]["delivery"], "latest");
  ASSERT_EQ(scene["streams"].size(), 1u);
  EXPECT_EQ(scene["streams"][0]["character"], r.cmu.name()) << "a skeleton the stream announced keeps its own name";
}

TEST(Viewer, ServesThePageAndThreeJsAndNothingElse) {
  Running r;
  ASSERT_TRUE(r.viewer);
  Connection c(r.viewer->address());
  const std::string head = c.Get("/");
  EXPECT_NE(head.find(" 200 "), std::string::npos) << head;
  EXPECT_NE(head.find("text/html"), std::string::npos) << head;
  const size_t at = head.find("content-length: ");
  ASSERT_NE(at, std::string::npos) << head;
  const std::string body = c.Body(std::stoul(head.substr(at + 16)));
  EXPECT_NE(body.find("/viewer.js"), std::string::npos);
  Connection three(r.viewer->address());
  EXPECT_NE(three.Get("/three/build/three.module.js").find(" 200 "), std::string::npos) << "libjs-three under /three/";
  Connection missing(r.viewer->address());
  EXPECT_NE(missing.Get("/config").find(" 404 "), std::string::npos);
  Connection climbing(r.viewer->address());
  const std::string escape = climbing.Get("/three/../../../../etc/passwd");
  EXPECT_EQ(escape.find(" 200 "), std::string::npos) << "a path out of the three.js directory: " << escape;
}

// A character file the configuration names is served by that name, read-only, and nothing else on
// disk is: not by a path, not by a path climbing out of it.
TEST(Viewer, ServesTheNamedCharacterFilesAndNothingElse) {
  const std::string path = ::testing::TempDir() + "viewer_test_hero.gltf";
  const std::string contents = R"({"asset":{"version":"2.0"}})";
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  std::fwrite(contents.data(), 1, contents.size(), f);
  std::fclose(f);
  ViewerOptions options;
  options.character_files = {{"hero", path}};
  options.stream_files = {{"mocap", path}};
  Running r(options);
  ASSERT_TRUE(r.viewer);
  Connection c(r.viewer->address());
  const std::string head = c.Get("/characters/hero");
  EXPECT_NE(head.find(" 200 "), std::string::npos) << head;
  const size_t at = head.find("content-length: ");
  ASSERT_NE(at, std::string::npos) << head;
  EXPECT_EQ(c.Body(std::stoul(head.substr(at + 16))), contents);
  Connection actor(r.viewer->address());
  EXPECT_NE(actor.Get("/streams/mocap").find(" 200 "), std::string::npos) << "the stream's source file";
  for (const std::string& other : std::vector<std::string>{"/characters/", "/characters/villain", "/characters/../../../etc/passwd", "/characters/%2e%2e/%2e%2e/etc/passwd",
                                  "/characters/" + path, "/characters//etc/passwd", "/characters/hero%00", "/streams/hero",
                                  "/characters/mocap", "/streams/../characters/hero/../../etc/passwd"}) {
    Connection refused(r.viewer->address());
    EXPECT_EQ(refused.Get(other).find(" 200 "), std::string::npos) << other;
  }
  std::remove(path.c_str());
}

// A glTF's buffers and images that are files beside it are served under its character's name, and only
// those; a glTF that does not parse is still served itself, with one line naming it.
TEST(Viewer, ServesTheFilesAGltfNamesBesideItAndNothingElse) {
  const std::string directory = ::testing::TempDir();
  const auto write = [&](const std::string& name, const std::string& contents) {
    std::FILE* f = std::fopen((directory + name).c_str(), "wb");
    ASSERT_NE(f, nullptr) << name;
    std::fwrite(contents.data(), 1, contents.size(), f);
    std::fclose(f);
  };
  const std::string buffer = std::string("\x01\x02\0\x03", 4), image = "a skin";
  write("viewer_test_beside.gltf", R"({"asset":{"version":"2.0"},"buffers":[{"uri":"viewer_test_beside.bin","byteLength":4},)"
                                   R"({"uri":"../viewer_test_beside.bin"},{"uri":"viewer_test_other.bin"}],"images":[{"uri":"viewer_test%20skin.png"}]})");
  write("viewer_test_beside.bin", buffer);
  write("viewer_test skin.png", image);
  write("viewer_test_other.bin", "named, but listed after a refused one");
  write("viewer_test_unlisted.bin", "beside, but named by no glTF");
  write("viewer_test_broken.gltf", R"({"buffers":[{"uri":"viewer_test_beside.bin"})");
  write("viewer_test_beside.glb", R"({"asset":{"version":"2.0"},"buffers":[{"uri":"viewer_test_beside.bin","byteLength":4}]})");
  std::FILE* log = std::tmpfile();
  ASSERT_NE(log, nullptr);
  ViewerOptions options;
  options.character_files = {{"hero", directory + "viewer_test_beside.gltf"}, {"broken", directory + "viewer_test_broken.gltf"},
                             {"binary", directory + "viewer_test_beside.glb"}};
  options.stream_files = {{"mocap", directory + "viewer_test_beside.gltf"}};
  options.log = log;
  Running r(options);
  ASSERT_TRUE(r.viewer);
  for (const auto& [path, contents] : std::vector<std::pair<std::string, std::string>>{
           {"/characters/hero/viewer_test_beside.bin", buffer}, {"/characters/hero/viewer_test%20skin.png", image},
           {"/characters/hero/viewer_test_other.bin", "named, but listed after a refused one"}, {"/streams/mocap/viewer_test_beside.bin", buffer}}) {
    Connection c(r.viewer->address());
    const std::string head = c.Get(path);
    EXPECT_NE(head.find(" 200 "), std::string::npos) << path << ": " << head;
    const size_t at = head.find("content-length: ");
    ASSERT_NE(at, std::string::npos) << head;
    EXPECT_EQ(c.Body(std::stoul(head.substr(at + 16))), contents) << path;
  }
  for (const std::string& other : std::vector<std::string>{"/characters/hero/viewer_test_unlisted.bin", "/characters/hero/viewer_test_beside.gltf",
                                  "/characters/hero/", "/characters/hero/../hero/viewer_test_unlisted.bin", "/characters/hero/%2e%2e/viewer_test_beside.bin",
                                  "/characters/hero/viewer_test_beside.bin/x", "/characters/broken/viewer_test_beside.bin", "/characters/viewer_test_beside.bin",
                                  "/streams/hero/viewer_test_beside.bin", "/characters/binary/viewer_test_beside.bin"}) {
    Connection refused(r.viewer->address());
    EXPECT_EQ(refused.Get(other).find(" 200 "), std::string::npos) << other;
  }
  Connection broken(r.viewer->address());
  EXPECT_NE(broken.Get("/characters/broken").find(" 200 "), std::string::npos) << "the glTF that does not parse, itself";
  std::rewind(log);
  std::string logged(4096, '\0');
  logged.resize(std::fread(logged.data(), 1, logged.size(), log));
  std::fclose(log);
  EXPECT_EQ(std::count(logged.begin(), logged.end(), '\n'), 1) << logged;
  EXPECT_NE(logged.find(directory + "viewer_test_broken.gltf"), std::string::npos) << logged;
  for (const char* name : {"viewer_test_beside.gltf", "viewer_test_beside.bin", "viewer_test skin.png", "viewer_test_other.bin",
                           "viewer_test_unlisted.bin", "viewer_test_broken.gltf", "viewer_test_beside.glb"}) {
    std::remove((directory + name).c_str());
  }
}

// Another origin's page in a browser may not read the poses, nor one reached through a rebound DNS name,
// nor a host outside the allowlist.
TEST(Viewer, RefusesForeignOriginsAndAddressesOutsideTheAllowlist) {
  Running r;
  ASSERT_TRUE(r.viewer);
  Connection foreign(r.viewer->address());
  EXPECT_FALSE(foreign.Upgrade("http://elsewhere.example"));
  // A name rebound to 127.0.0.1 makes the Origin match the Host: the name itself gives it away.
  Connection rebound(r.viewer->address());
  const std::string name = "rebound.example:" + std::to_string(r.viewer->address().port());
  rebound.SetHost(name);
  EXPECT_FALSE(rebound.Upgrade("http://" + name));
  Connection own(r.viewer->address());
  EXPECT_TRUE(own.Upgrade("http://" + r.viewer->address().ToString()));
  Connection local(r.viewer->address());
  local.SetHost("localhost:" + std::to_string(r.viewer->address().port()));
  EXPECT_TRUE(local.Upgrade("http://localhost:" + std::to_string(r.viewer->address().port())));
  EXPECT_EQ(r.viewer->counters().refused, 2u);

  ViewerOptions only_elsewhere;
  only_elsewhere.allow = {net::AddressRange::Parse("10.0.0.0/8").value()};
  Running limited(only_elsewhere);
  ASSERT_TRUE(limited.viewer);
  Connection outside(limited.viewer->address());
  EXPECT_TRUE(outside.Get("/").empty()) << "closed without an answer";
  EXPECT_EQ(limited.viewer->counters().refused, 1u);
}

// A page that stops reading gets nothing queued for it: once its connection is full the viewer skips
// the frames it cannot take, sends the newest when it reads again, and goes on serving another page.
TEST(Viewer, APageThatStopsReadingIsSkippedNotQueued) {
  Running r;
  ASSERT_TRUE(r.viewer);
  Connection stalled(r.viewer->address(), 4096);
  ASSERT_TRUE(stalled.Upgrade());
  const json first = stalled.Next("frame");
  ASSERT_FALSE(first.is_null());
  std::this_thread::sleep_for(3s);  // about 180 frame messages of some 2 KB: far beyond the buffers
  const uint64_t ticks = r.viewer->counters().ticks;
  uint64_t received = 0, last = first["tick"].get<uint64_t>();
  while (last < ticks) {
    const json m = stalled.Next("frame");
    ASSERT_FALSE(m.is_null());
    last = m["tick"].get<uint64_t>();
    ++received;
  }
  EXPECT_LT(received, ticks - first["tick"].get<uint64_t>()) << "every frame was queued for the stalled page";
  EXPECT_GT(r.viewer->counters().frames_skipped, 0u);
  Connection live(r.viewer->address());
  ASSERT_TRUE(live.Upgrade());
  const json a = live.Next("frame"), b = live.Next("frame");
  ASSERT_FALSE(a.is_null());
  ASSERT_FALSE(b.is_null());
  EXPECT_GT(b["tick"].get<uint64_t>(), a["tick"].get<uint64_t>());
}

// Waits until `done` says the viewer's counters are as wanted.
bool WaitForCounters(const Viewer& viewer, const std::function<bool(const ViewerCounters&)>& done) {
  for (int i = 0; i < 300; ++i, std::this_thread::sleep_for(10ms)) {
    if (done(viewer.counters())) return true;
  }
  return false;
}

// `view`'s viewer: its own page drives the player; what is not a command is counted and dropped, and a
// client that sends no Origin (not a browser's page) may watch but not drive.
TEST(Viewer, APageOfItsOwnOriginDrivesThePlayer) {
  PlayerControl player;
  player.Publish({.frame = 7, .frames = 100, .loop_first = 0, .loop_last = 99, .speed = 1, .playing = 0});
  ViewerOptions options;
  options.player = &player;
  Running r(options);
  ASSERT_TRUE(r.viewer);
  Connection page(r.viewer->address());
  ASSERT_TRUE(page.Upgrade("http://" + r.viewer->address().ToString()));
  const json frame = page.Next("frame");
  ASSERT_FALSE(frame.is_null());
  EXPECT_EQ(frame["player"]["frame"], 7);
  EXPECT_EQ(frame["player"]["frames"], 100);
  EXPECT_EQ(frame["player"]["playing"], false);

  ASSERT_TRUE(page.Send(R"({"command":"seek","frame":42})"));
  ASSERT_TRUE(page.Send(R"({"command":"seek","frame":4.2})"));
  ASSERT_TRUE(page.Send("{not json"));
  ASSERT_TRUE(page.Send(R"({"command":"step","by":1,"then":"more"})"));
  ASSERT_TRUE(page.Send(R"({"command":"seek","frame":)" + std::string(300, '1') + "}"));  // over 256 bytes
  ASSERT_TRUE(page.Send(R"({"command":"pause"})"));
  EXPECT_TRUE(WaitForCounters(*r.viewer, [](const ViewerCounters& c) { return c.commands == 2 && c.commands_refused == 4; }))
      << r.viewer->counters().commands << " commands, " << r.viewer->counters().commands_refused << " refused";
  PlayerCommand got;
  ASSERT_TRUE(player.Receive(got));
  EXPECT_EQ(got.kind, PlayerCommand::Kind::kSeek);
  EXPECT_EQ(got.frame, 42);
  ASSERT_TRUE(player.Receive(got));
  EXPECT_EQ(got.kind, PlayerCommand::Kind::kPause);
  EXPECT_FALSE(player.Receive(got));

  Connection no_origin(r.viewer->address());
  ASSERT_TRUE(no_origin.Upgrade());
  ASSERT_FALSE(no_origin.Next("frame").is_null());
  ASSERT_TRUE(no_origin.Send(R"({"command":"play"})"));
  EXPECT_TRUE(WaitForCounters(*r.viewer, [](const ViewerCounters& c) { return c.commands_ignored == 1; }));
  EXPECT_FALSE(player.Receive(got));
  EXPECT_EQ(r.viewer->counters().commands, 2u);
}

// `serve --viewer`'s viewer has no player: a command from its own page changes nothing, the feed says
// there is no player and the source's poses go on arriving.
TEST(Viewer, WithoutAPlayerACommandChangesNothing) {
  Running r;
  ASSERT_TRUE(r.viewer);
  Connection page(r.viewer->address());
  ASSERT_TRUE(page.Upgrade("http://" + r.viewer->address().ToString()));
  json before = page.Next("frame");
  for (int i = 0; i < 200 && !before.is_null() && before["streams"].empty(); ++i) before = page.Next("frame");
  ASSERT_FALSE(before.is_null());
  ASSERT_FALSE(before["streams"].empty());
  EXPECT_TRUE(before["player"].is_null());
  ASSERT_TRUE(page.Send(R"({"command":"pause"})"));
  ASSERT_TRUE(page.Send(R"({"command":"seek","frame":0})"));
  EXPECT_TRUE(WaitForCounters(*r.viewer, [](const ViewerCounters& c) { return c.commands_ignored == 2; }));
  const uint64_t writes = before["streams"][0]["writes"].get<uint64_t>();
  json after = page.Next("frame");
  for (int i = 0; i < 300 && !after.is_null() && after["streams"][0]["writes"].get<uint64_t>() < writes + 20; ++i) after = page.Next("frame");
  ASSERT_FALSE(after.is_null());
  EXPECT_GE(after["streams"][0]["writes"].get<uint64_t>(), writes + 20) << "the source's poses stopped";
  EXPECT_TRUE(after["player"].is_null());
  EXPECT_EQ(r.viewer->counters().commands, 0u);
  EXPECT_EQ(r.viewer->counters().commands_refused, 0u);
}

TEST(Viewer, ConnectionCapsPerHostAndInAll) {
  ConnectionCaps caps(3, 2);
  const net::Endpoint a = *net::Endpoint::Parse("127.0.0.2:1000"), a2 = a.WithPort(1001), a3 = a.WithPort(1002);
  const net::Endpoint b = *net::Endpoint::Parse("127.0.0.1:1000"), c = *net::Endpoint::Parse("[::1]:5");
  int handles[5];
  EXPECT_TRUE(caps.Admit(a));
  caps.Opened(&handles[0], a);
  caps.Opened(&handles[1], a2);  // the same host from another port
  EXPECT_EQ(caps.open_from(a3), 2u);
  EXPECT_FALSE(caps.Admit(a3));  // the host's cap
  EXPECT_TRUE(caps.Admit(b));
  caps.Opened(&handles[2], b);
  EXPECT_FALSE(caps.Admit(c));  // the total cap
  caps.Closed(&handles[0]);
  caps.Closed(&handles[0]);  // twice: ignored
  caps.Closed(&handles[4]);  // never opened: ignored
  EXPECT_EQ(caps.open(), 2u);
  EXPECT_TRUE(caps.Admit(a3));
  EXPECT_TRUE(caps.Admit(c));
}

// --- Contact markers ---------------------------------------------------------------------------------

// A frame's target says which feet are planted, and where, for an output with contacts on; with
// contacts off it has none.
TEST(ViewModel, FrameMessageSaysWhichFeetArePlanted) {
  WorldPose pose;
  pose.positions.assign(2, glm::vec3(0.0f));
  pose.rotations.assign(2, glm::quat(1, 0, 0, 0));
  const std::vector<std::optional<float>> fidelity(2);
  engine::ObservedFeet observed;
  observed[0] = {true, false, 1.0f, Vec3(10, 0, 20), Vec3(0.0f)};  // the left heel down, in centimetres
  observed[1] = {false, false, 0.5f, Vec3(0.0f), Vec3(0.0f)};      // the right foot lifting
  const AxisConvention centimetres{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 100.0};
  const FootMarkers feet = DisplayFeet(observed, centimetres);
  const PoseView targets[] = {{"1", 5, &pose, &fidelity, &feet}, {"2", 5, &pose, &fidelity, nullptr}};
  const json frame = json::parse(FrameMessage(7, {}, targets));
  const json& left = frame["targets"][0]["contacts"][0];
  EXPECT_EQ(left["side"], "left");
  EXPECT_EQ(left["planted"], true);
  EXPECT_EQ(left["heel"], true);
  EXPECT_EQ(left["toe"], false);
  EXPECT_DOUBLE_EQ(left["weight"].get<double>(), 1.0);
  EXPECT_NEAR(left["heel_lock"][0].get<double>(), 0.1, 1e-6) << "in the display frame: metres";
  EXPECT_NEAR(left["heel_lock"][2].get<double>(), 0.2, 1e-6);
  const json& right = frame["targets"][0]["contacts"][1];
  EXPECT_EQ(right["side"], "right");
  EXPECT_EQ(right["planted"], false);
  EXPECT_TRUE(frame["targets"][1]["contacts"].is_null()) << "contacts off";
}

// Through the running server: a source standing still is planted on both feet, so the feed marks both
// feet of a HumanIK with contacts on planted, locked under its feet as shown, and a HumanIK with
// contacts off has no contacts.
TEST(Viewer, FeedMarksThePlantedFeetOfAnOutputWithContactsOn) {
  Running r;
  ASSERT_TRUE(r.viewer);
  std::vector<client::Subscriber> subscribers;
  for (const bool contacts : {false, true}) {
    SubscriptionRequest request;
    request.stream = "mocap";
    request.character = "humanik";
    request.retarget.contacts = contacts;
    Result<client::Subscriber> s = client::Subscriber::Subscribe(r.server->Bound("subscribers")[0], request);
    ASSERT_TRUE(s.ok()) << s.message();
    subscribers.push_back(std::move(*s));
  }
  Connection page(r.viewer->address());
  ASSERT_TRUE(page.Upgrade());
  json scene;
  for (int i = 0; i < 200 && (scene.is_null() || scene["targets"].size() < 2); ++i) scene = page.Next("scene");
  ASSERT_FALSE(scene.is_null());
  ASSERT_EQ(scene["targets"].size(), 2u);
  const Skeleton humanik = Builtin("humanik.skel");
  std::string with_contacts;
  size_t with_contacts_at = 0;  // its place in the scene's targets
  for (size_t i = 0; i < scene["targets"].size(); ++i) {
    const json& t = scene["targets"][i];
    ASSERT_TRUE(t.contains("contacts")) << "each target says whether its output has contacts on";
    if (t["contacts"].is_null()) continue;
    with_contacts = t["id"];
    with_contacts_at = i;
    const json& feet = t["contacts"]["feet"];
    ASSERT_EQ(feet.size(), 2u);
    EXPECT_EQ(humanik[feet[0]["ankle"].get<size_t>()].name, "LeftFoot");
    EXPECT_EQ(humanik[feet[1]["ankle"].get<size_t>()].name, "RightFoot");
  }
  ASSERT_FALSE(with_contacts.empty()) << "one target's scene has contacts";

  // Once both feet have blended in, each lock is under its ankle as the feed shows it.
  json frame, feet;
  for (int i = 0; i < 300; ++i) {
    frame = page.Next("frame");
    ASSERT_FALSE(frame.is_null());
    for (const json& t : frame["targets"]) {
      ASSERT_TRUE(t.contains("contacts"));
      if (t["id"] != with_contacts) {
        EXPECT_TRUE(t["contacts"].is_null());
      } else {
        feet = t["contacts"];
      }
    }
    if (!feet.is_null() && feet[0]["weight"] == 1 && feet[1]["weight"] == 1) break;
  }
  ASSERT_FALSE(feet.is_null());
  const json& target = *std::find_if(frame["targets"].begin(), frame["targets"].end(), [&](const json& t) { return t["id"] == with_contacts; });
  for (size_t side = 0; side < 2; ++side) {
    const json& foot = feet[side];
    EXPECT_EQ(foot["planted"], true) << side;
    EXPECT_EQ(foot["heel"], true) << side;
    EXPECT_DOUBLE_EQ(foot["weight"].get<double>(), 1.0) << side;
    const size_t ankle = scene["targets"][with_contacts_at]["contacts"]["feet"][side]["ankle"].get<size_t>();
    for (const size_t k : {size_t{0}, size_t{2}}) {
      EXPECT_NEAR(foot["heel_lock"][k].get<double>(), target["p"][3 * ankle + k].get<double>(), 1e-3) << side << " axis " << k;
    }
  }
}

}  // namespace
}  // namespace animera::viewer
