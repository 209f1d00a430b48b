// SPDX-License-Identifier: MIT
//
// The server engine without sockets: datagrams in, datagrams out, rig builds run synchronously.
#include <cmath>
#include <cstring>
#include <deque>
#include <map>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "io/bvh.h"
#include "io/skeleton_file.h"
#include "io/formats.h"
#include "kernel/retarget_job.h"
#include "contacts/contact_clip.h"
#include "engine/engine.h"
#include "protocols/native/decoder.h"
#include "protocols/native/messages.h"
#include "protocols/registry/output_formats.h"
#include "server/config.h"
#include "native_client.h"
#include "random_rig.h"
#include "test_support.h"
#include "protocols/registry/output_formats.h"

namespace animera::engine {
namespace {

using server::DefaultServerConfig;
using server::ServerConfig;


constexpr uint64_t kMs = 1'000'000;

// An engine with rig builds queued and run on demand, and helpers to feed it; what the engine sends is
// collected in `sent` (the harness is the outbox's transmitter, as the shell's send path is).
struct Harness final : Transmitter {
  std::deque<std::unique_ptr<RetargetBuild>> builds;
  native::Decoder ingress{native::Port::kIngress};
  native::Decoder control{native::Port::kSubscribers, &DefaultOutputFormat()};
  Engine engine;
  Outbox out;
  uint64_t now = 1'000 * kMs;
  std::vector<std::vector<uint8_t>> sent;  // everything the engine sent, in order
  std::vector<net::Endpoint> sent_to;      // and where
  std::map<std::string, std::vector<uint8_t>> tokens;  // what the server gave each client address
  size_t challenges_answered = 0;
  size_t transmits = 0;  // calls of the transmitter
  net::Endpoint client = net::Endpoint::LoopbackV4(40000);
  net::Endpoint source = net::Endpoint::LoopbackV4(40001);
  int64_t wall_minus_local = 0;  // what the shell would read: CLOCK_REALTIME minus CLOCK_MONOTONIC

  explicit Harness(ServerConfig config = DefaultServerConfig(), PoseBoard* board = nullptr, size_t outbox = 0)
      : engine(WithFormats(config), [this](std::unique_ptr<RetargetBuild> b) { builds.push_back(std::move(b)); }, now, board),
        out(*this, outbox != 0 ? outbox : OutboxCapacity(engine.config())) {}

  static ServerConfig WithFormats(ServerConfig& config) {
    for (Destination& d : config.destinations) {
      if (d.format == nullptr) d.format = &DefaultOutputFormat();
    }
    return std::move(config);
  }
  uint64_t Now() override { return now; }
  void Transmit(std::span<const Outbound> datagrams, std::span<char> taken) override {
    ++transmits;
    sent_to.resize(std::min(sent_to.size(), sent.size()));  // a test cleared `sent`
    for (size_t i = 0; i < datagrams.size(); ++i) {
      sent.emplace_back(datagrams[i].bytes.begin(), datagrams[i].bytes.end());
      sent_to.push_back(*datagrams[i].to);
      taken[i] = 1;
    }
  }
  void RunBuilds() {
    while (!builds.empty()) {
      std::unique_ptr<RetargetBuild> b = std::move(builds.front());
      builds.pop_front();
      b->Run();
      engine.CompleteBuild(std::move(b), out);
    }
  }
  void Tick() { engine.Tick(now, out); }
  void OnClock(uint64_t at) { engine.OnClock(at, out, wall_minus_local); }
  void Reconfigure(ServerConfig config) { engine.Reconfigure(WithFormats(config), now, out); }
  StatsInfo Snapshot() const { return engine.Snapshot(now, out.counts()); }
  void Ingress(std::vector<std::vector<uint8_t>> datagrams) { IngressFrom(std::move(datagrams), source); }
  // `keyed`: as the shell hands over datagrams whose shared-key tag verified.
  void IngressFrom(std::vector<std::vector<uint8_t>> datagrams, const net::Endpoint& from, bool keyed = false) {
    std::vector<Datagram> batch;
    for (auto& d : datagrams) batch.push_back({std::span<uint8_t>(d), from, now, false, 0, keyed});
    engine.OnDatagrams(batch, ingress, now, out, wall_minus_local);
  }
  // As a client does: with the token the server gave this address, and, when the server challenges
  // it instead of answering, once more with the new token (the Challenge is then taken out of `sent`).
  void Control(const std::vector<uint8_t>& datagram, const net::Endpoint& from) {
    for (int round = 0; round < 2; ++round) {
      auto token = tokens.find(from.ToString());
      const size_t before = sent.size(), unproven = drops(DropReason::kUnproven);
      RawControl(token == tokens.end() ? datagram : test::WithToken(datagram, token->second), from);
      for (size_t i = before; i < sent.size();) {
        if (std::optional<std::vector<uint8_t>> t = test::ChallengeTokenOf(sent[i]); t && sent_to[i] == from) {
          tokens[from.ToString()] = std::move(*t);
          sent.erase(sent.begin() + static_cast<ptrdiff_t>(i));
          sent_to.erase(sent_to.begin() + static_cast<ptrdiff_t>(i));
        } else {
          ++i;
        }
      }
      if (drops(DropReason::kUnproven) == unproven) return;  // served (perhaps with a renewed token)
      ++challenges_answered;
    }
  }
  // Exactly these bytes, as an attacker or an old client sends them.
  void RawControl(std::vector<uint8_t> datagram, const net::Endpoint& from) {
    Datagram in{std::span<uint8_t>(datagram), from, now, false, 0};
    engine.OnDatagrams(std::span<Datagram>(&in, 1), control, now, out);
  }
  size_t drops(DropReason r) const {
    return engine.stats().drops[static_cast<size_t>(r)] + (r == DropReason::kSendFailed ? out.counts().frames_failed : 0);
  }
};

std::vector<uint8_t> Bytes(const flatbuffers::FlatBufferBuilder& b) { return {b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()}; }

std::vector<uint8_t> Announcement(const std::string& stream, const Skeleton& skeleton, uint64_t session = 7) {
  flatbuffers::FlatBufferBuilder b;
  native::BuildSkeletonAnnouncement(b, stream, session, skeleton);
  return Bytes(b);
}

std::vector<uint8_t> Frame(const std::string& stream, uint64_t sequence, std::span<const Quat> rotations,
                           Vec3 root = Vec3(1, 2, 3), uint64_t session = 7) {
  flatbuffers::FlatBufferBuilder b;
  native::BuildSourceFrame(b, {stream, sequence, session, 10, 20, root}, rotations);
  return Bytes(b);
}

std::vector<uint8_t> Subscribe(const std::string& stream, const std::string& character, uint64_t request_id = 1,
                               SubscriptionAction action = SubscriptionAction::kSubscribe, bool align = true,
                               timing::Delivery delivery = {}) {
  SubscriptionRequest r;
  r.action = action;
  r.stream = stream;
  r.character = character;
  r.request_id = request_id;
  r.retarget.align_rest_pose = align;
  r.delivery = delivery;
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, r);
  return Bytes(b);
}

Skeleton Cmu() { return std::move(LoadCharacter(test::BuiltinCharacter("cmu.bvh"), SkeletonOnly()).value().skeleton); }

std::vector<const fb::TargetFrame*> Frames(const Harness& h) {
  std::vector<const fb::TargetFrame*> out;
  for (const auto& d : h.sent) {
    if (native::Inspect(d).kind == native::MessageKind::kTargetFrame) out.push_back(fb::GetTargetFrame(d.data()));
  }
  return out;
}
std::vector<AckInfo> Acks(const Harness& h) {
  std::vector<AckInfo> out;
  for (const auto& d : h.sent) {
    if (native::Inspect(d).kind == native::MessageKind::kSubscriptionAck) out.push_back(native::ReadSubscriptionAck(*fb::GetSubscriptionAck(d.data())));
  }
  return out;
}

TEST(Engine, SubscriberBeforeSourceGetsPendingThenOkThenFrames) {
  Harness h;
  h.Control(Subscribe("mocap", "humanik"), h.client);
  ASSERT_EQ(Acks(h).size(), 1u);
  EXPECT_EQ(Acks(h)[0].status, AckStatus::kPending);
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.RunBuilds();
  ASSERT_EQ(Acks(h).size(), 2u);
  const AckInfo ok = Acks(h)[1];
  EXPECT_EQ(ok.status, AckStatus::kOk) << ok.message;
  EXPECT_EQ(ok.target_joints.size(), 22u);
  EXPECT_EQ(ok.target_joints[0], "Hips");
  EXPECT_NE(ok.coverage_report.find("LowerBack * Spine"), std::string::npos) << ok.coverage_report;

  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  pose[3] = FromGlm(glm::angleAxis(0.5, glm::dvec3(1, 0, 0)));
  h.Ingress({Frame("mocap", 1, pose)});
  const auto frames = Frames(h);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0]->sequence(), 1u);
  EXPECT_EQ(frames[0]->rotations()->size(), 22u);
  EXPECT_EQ(frames[0]->server_send_time_ns(), h.now);
  EXPECT_EQ(frames[0]->capture_time_ns(), 10u);
  EXPECT_EQ(frames[0]->source_send_time_ns(), 20u);
  EXPECT_EQ(frames[0]->root_joint(), 0);
  EXPECT_EQ(h.out.counts().frames_out, 1u);
}

// The pose board (what the viewer reads) holds exactly what the frame path sent: the source pose as
// received, the target pose as in the subscriber's TargetFrame, and the coverage the ack reported.
TEST(Engine, PoseBoardHoldsTheSentPosesAndWhatTheyArePosesOf) {
  PoseBoard board;
  Harness h(DefaultServerConfig(), &board);
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  EXPECT_EQ(board.Scene()->outputs.size(), 0u) << "published at Tick, not before";
  h.Tick();
  const std::shared_ptr<const ObservedScene> scene = board.Scene();
  ASSERT_EQ(scene->streams.size(), 1u);
  ASSERT_EQ(scene->outputs.size(), 1u);
  EXPECT_EQ(scene->streams[0].name, "mocap");
  EXPECT_EQ(*scene->streams[0].skeleton, cmu);
  const ObservedOutput& output = scene->outputs[0];
  EXPECT_EQ(output.stream, "mocap");
  EXPECT_EQ(output.target->name(), "HumanIK");
  EXPECT_EQ(output.subscriptions, 1u);
  EXPECT_EQ(output.destinations, 0u);
  ASSERT_EQ(Acks(h).size(), 1u);
  EXPECT_EQ(output.coverage.Summary(), Acks(h)[0].message);
  std::vector<Quat> read;
  Vec3 root(0.0f);
  uint64_t writes = 0;
  EXPECT_FALSE(scene->streams[0].track->Read(read, root, writes)) << "no pose yet";

  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  for (uint64_t f = 1; f <= 3; ++f) {
    pose[3] = FromGlm(glm::angleAxis(0.2 * static_cast<double>(f), glm::dvec3(1, 0, 0)));
    h.Ingress({Frame("mocap", f, pose, Vec3(1, 2, static_cast<float>(f)))});
  }
  ASSERT_TRUE(scene->streams[0].track->Read(read, root, writes));
  EXPECT_EQ(writes, 3u);
  EXPECT_EQ(read, pose);
  EXPECT_EQ(root, Vec3(1, 2, 3));
  const auto frames = Frames(h);
  ASSERT_EQ(frames.size(), 3u);
  ASSERT_TRUE(output.track->Read(read, root, writes));
  EXPECT_EQ(writes, 3u);
  const std::span<const Quat> sent = native::Rotations(*frames.back());
  EXPECT_EQ(read, std::vector<Quat>(sent.begin(), sent.end()));
  EXPECT_EQ(root, native::ToVec3(frames.back()->root_position()));

  // The subscriber leaves: the output goes from the next scene, and the version says it changed.
  h.Control(Subscribe("mocap", "humanik", 2, SubscriptionAction::kUnsubscribe), h.client);
  h.Tick();
  EXPECT_EQ(board.Scene()->outputs.size(), 0u);
  EXPECT_GT(board.Scene()->version, scene->version);
}

// At display rate: of poses 1 ms apart, a board with a 5 ms interval gets one in five, source and target
// together, and the subscriber still gets every frame.
TEST(Engine, PoseBoardKeepsOnePosePerIntervalPerStream) {
  PoseBoard board(5 * kMs);
  Harness h(DefaultServerConfig(), &board);
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  h.Tick();
  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  for (uint64_t f = 1; f <= 20; ++f) {
    h.now += kMs;
    h.Ingress({Frame("mocap", f, pose)});
  }
  EXPECT_EQ(Frames(h).size(), 20u);
  const std::shared_ptr<const ObservedScene> scene = board.Scene();
  ASSERT_EQ(scene->outputs.size(), 1u);
  std::vector<Quat> read;
  Vec3 root(0.0f);
  uint64_t source_writes = 0, target_writes = 0;
  ASSERT_TRUE(scene->streams[0].track->Read(read, root, source_writes));
  ASSERT_TRUE(scene->outputs[0].track->Read(read, root, target_writes));
  EXPECT_EQ(source_writes, 4u);
  EXPECT_EQ(target_writes, 4u);
}

TEST(Engine, FramesEqualTheOfflineRetargetOfTheSameInput) {
  Harness h;
  Result<BvhFile> capture = LoadBvh(test::Capture("01_01.bvh"));
  ASSERT_TRUE(capture.ok());
  h.Ingress({Announcement("mocap", capture->skeleton)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  const Skeleton humanik = std::move(LoadCharacter(test::BuiltinCharacter("humanik.skel"), SkeletonOnly()).value().skeleton);
  const Retarget offline = BuildRetarget(capture->skeleton, humanik, AutoJointMap(capture->skeleton, humanik)).value();
  for (uint64_t f = 0; f < 300; ++f) {
    h.Ingress({Frame("mocap", f + 1, capture->motion.Frame(f), capture->motion.root_positions[f])});
  }
  const auto frames = Frames(h);
  ASSERT_EQ(frames.size(), 300u);
  for (size_t f = 0; f < frames.size(); ++f) {
    std::vector<Quat> want(humanik.size());
    Vec3 root(0.0f);
    ASSERT_TRUE((RetargetJob{&offline.table, capture->motion.Frame(f), capture->motion.root_positions[f], want, &root}.Run()));
    const std::span<const Quat> got = native::Rotations(*frames[f]);
    for (size_t j = 0; j < want.size(); ++j) ASSERT_EQ(got[j], want[j]) << "frame " << f << " joint " << j;
    EXPECT_EQ(native::ToVec3(frames[f]->root_position()), root);
  }
}

// With contacts on, the output carries state from frame to frame: live equals the offline retarget
// (what `animera retarget --contacts on` writes) frame for frame, when the frames carry the capture
// times the player stamps (tools::Play: the clip's frame f at start + round(f * frame_time)).
struct ContactsCase {
  BvhFile capture = LoadBvh(test::Capture("01_01.bvh")).value();
  Skeleton humanik = std::move(LoadCharacter(test::BuiltinCharacter("humanik.skel"), SkeletonOnly()).value().skeleton);

  std::vector<uint8_t> Subscription(timing::Delivery delivery = {}) const {
    SubscriptionRequest r;
    r.stream = "mocap";
    r.character = "humanik";
    r.retarget.contacts = true;
    r.delivery = delivery;
    flatbuffers::FlatBufferBuilder b;
    native::BuildSubscription(b, r);
    return Bytes(b);
  }
  // Clip frame `f` as a played frame with this sequence, session and start time.
  std::vector<uint8_t> Played(size_t f, uint64_t sequence, uint64_t session, uint64_t start_ns, size_t first) const {
    const uint64_t at = start_ns + static_cast<uint64_t>(contacts::FrameTimeNs(f - first, capture.motion.frame_time));
    flatbuffers::FlatBufferBuilder b;
    native::BuildSourceFrame(b, {"mocap", sequence, session, at, at, capture.motion.root_positions[f]}, capture.motion.Frame(f));
    return Bytes(b);
  }
  // The offline retarget with contacts of clip frames [first, last).
  Motion Offline(size_t first, size_t last) const {
    Motion part = capture.motion;
    part.rotations.assign(capture.motion.rotations.begin() + static_cast<ptrdiff_t>(first * part.joint_count),
                          capture.motion.rotations.begin() + static_cast<ptrdiff_t>(last * part.joint_count));
    part.root_positions.assign(capture.motion.root_positions.begin() + static_cast<ptrdiff_t>(first),
                               capture.motion.root_positions.begin() + static_cast<ptrdiff_t>(last));
    RetargetOptions on;
    on.contacts = true;
    contacts::ContactRetarget built = contacts::BuildContactRetarget(capture.skeleton, humanik, AutoJointMap(capture.skeleton, humanik), on).value();
    return contacts::RetargetClipWithContacts(built.retarget, built.contacts.get(), part);
  }
};

void ExpectFramesEqual(const std::vector<const fb::TargetFrame*>& frames, size_t from, const Motion& want, bool& legs_moved,
                       const Motion* copy = nullptr) {
  ASSERT_LE(from + want.frame_count(), frames.size());
  for (size_t f = 0; f < want.frame_count(); ++f) {
    const std::span<const Quat> got = native::Rotations(*frames[from + f]);
    for (size_t j = 0; j < want.joint_count; ++j) ASSERT_EQ(got[j], want.Frame(f)[j]) << "frame " << f << " joint " << j;
    ASSERT_EQ(native::ToVec3(frames[from + f]->root_position()), want.root_positions[f]) << "frame " << f;
    if (copy != nullptr) legs_moved = legs_moved || !std::equal(got.begin(), got.end(), copy->Frame(f).begin());
  }
}

TEST(Engine, FramesWithContactsEqualTheOfflineRetargetWithContacts) {
  Harness h;
  const ContactsCase c;
  h.Ingress({Announcement("mocap", c.capture.skeleton)});
  h.Control(c.Subscription(), h.client);
  h.RunBuilds();
  constexpr size_t kFrames = 600;
  const uint64_t start = 5'000'000'000;
  for (size_t f = 0; f < kFrames; ++f) h.Ingress({c.Played(f, f + 1, 7, start, 0)});
  const auto frames = Frames(h);
  ASSERT_EQ(frames.size(), kFrames);
  const Motion want = c.Offline(0, kFrames);
  // The pass changed the legs (else this would only repeat the test without contacts).
  RetargetOptions on;
  on.contacts = true;
  const Retarget scaled = contacts::BuildContactRetarget(c.capture.skeleton, c.humanik, AutoJointMap(c.capture.skeleton, c.humanik), on).value().retarget;
  Motion part = c.capture.motion;
  part.rotations.resize(kFrames * part.joint_count);
  part.root_positions.resize(kFrames);
  const Motion copy = RetargetClip(scaled, part);
  bool legs_moved = false;
  ExpectFramesEqual(frames, 0, want, legs_moved, &copy);
  EXPECT_TRUE(legs_moved);
}

// A source that restarts (a new session) starts its outputs' contacts afresh: after it, the frames
// equal the offline retarget of the clip from where the new session begins.
TEST(Engine, ASourceRestartResetsTheContactsPass) {
  Harness h;
  const ContactsCase c;
  h.Ingress({Announcement("mocap", c.capture.skeleton)});
  h.Control(c.Subscription(), h.client);
  h.RunBuilds();
  const uint64_t start = 5'000'000'000;
  for (size_t f = 0; f < 300; ++f) h.Ingress({c.Played(f, f + 1, 7, start, 0)});
  // The new session goes on at the same pace, so only the restart can tell the pass to start again.
  const uint64_t resumed = start + static_cast<uint64_t>(contacts::FrameTimeNs(300, c.capture.motion.frame_time));
  h.Ingress({Announcement("mocap", c.capture.skeleton, 8)});
  for (size_t f = 300; f < 600; ++f) h.Ingress({c.Played(f, f - 299, 8, resumed, 300)});
  const auto frames = Frames(h);
  ASSERT_EQ(frames.size(), 600u);
  bool unused = false;
  ExpectFramesEqual(frames, 300, c.Offline(300, 600), unused);
}

TEST(Engine, KeepsOnlyTheNewestFrameOfABatch) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 1, pose), Frame("mocap", 2, pose), Frame("mocap", 3, pose)});
  const auto frames = Frames(h);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0]->sequence(), 3u);
  EXPECT_EQ(h.drops(DropReason::kSupersededInBatch), 2u);
}

// A decoder that takes frames and subscriptions on one socket, as a protocol may: the native ingress
// and control decoders behind one.
class MixedDecoder final : public IngressDecoder {
 public:
  void Decode(Datagram& d, IngressSink& sink) override {
    (native::Inspect(d.bytes).kind == native::MessageKind::kSourceFrame ? ingress_ : control_).Decode(d, sink);
  }

 private:
  native::Decoder ingress_{native::Port::kIngress};
  native::Decoder control_{native::Port::kSubscribers, &DefaultOutputFormat()};
};

// Frames listed in the outbox point at their recipients' addresses: a control request later in the same
// batch, which adds recipients (and grows their list), finds the earlier frames sent already, each to the
// addresses that were its recipients. (Under AddressSanitizer a frame left pointing into the old list
// would be a use after free.)
TEST(Engine, ControlLaterInABatchDoesNotMoveTheAddressesOfFramesListedBeforeIt) {
  ServerConfig config = DefaultServerConfig();
  config.publish_every_frame = true;  // each frame is listed as it is decoded
  config.validate_addresses = false;
  Harness h(config);
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  std::vector<std::vector<uint8_t>> batch = {Frame("mocap", 1, pose)};
  std::vector<net::Endpoint> from = {h.source};
  for (uint16_t port = 41001; port <= 41006; ++port) {  // more than the recipient list's first capacity
    batch.push_back(Subscribe("mocap", "humanik", port));
    from.push_back(net::Endpoint::LoopbackV4(port));
  }
  batch.push_back(Frame("mocap", 2, pose));
  from.push_back(h.source);
  std::vector<Datagram> datagrams;
  for (size_t i = 0; i < batch.size(); ++i) datagrams.push_back({std::span<uint8_t>(batch[i]), from[i], h.now, false, 0});
  h.sent.clear();
  MixedDecoder mixed;
  h.engine.OnDatagrams(datagrams, mixed, h.now, h.out);
  std::map<uint64_t, std::vector<uint16_t>> ports_of_sequence;
  for (size_t i = 0; i < h.sent.size(); ++i) {
    if (native::Inspect(h.sent[i]).kind != native::MessageKind::kTargetFrame) continue;
    ports_of_sequence[fb::GetTargetFrame(h.sent[i].data())->sequence()].push_back(h.sent_to[i].port());
  }
  EXPECT_EQ(ports_of_sequence[1], std::vector<uint16_t>{h.client.port()}) << "frame 1 went to the one subscriber it had";
  EXPECT_EQ(ports_of_sequence[2], (std::vector<uint16_t>{h.client.port(), 41001, 41002, 41003, 41004, 41005, 41006}))
      << "frame 2 to every subscriber, each at its own address";
}

// Every kind of bad input is counted under its own reason and the good stream keeps flowing.
TEST(Engine, PublishEveryFrameSendsEveryFrameOfABatch) {
  ServerConfig config = DefaultServerConfig();
  config.publish_every_frame = true;
  Harness h(config);
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  std::vector<std::vector<uint8_t>> batch;
  for (uint64_t i = 1; i <= 40; ++i) batch.push_back(Frame("mocap", i, pose));  // more than one ring of builders
  h.Ingress(batch);
  const auto frames = Frames(h);
  ASSERT_EQ(frames.size(), 40u);
  for (size_t i = 0; i < frames.size(); ++i) EXPECT_EQ(frames[i]->sequence(), i + 1) << "in order, none skipped or reused";
  EXPECT_EQ(h.drops(DropReason::kSupersededInBatch), 0u);
}

TEST(Engine, BadInputTableIsCountedAndTheGoodStreamFlows) {
  ServerConfig config = DefaultServerConfig();
  config.max_subscriptions_per_address = 4;
  config.subscribe_requests_per_second = 20;
  Harness h(config);
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("good", cmu)});
  h.Control(Subscribe("good", "humanik"), h.client);
  h.RunBuilds();
  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  uint64_t sequence = 0;
  auto good_frame = [&] { return Frame("good", ++sequence, pose); };

  auto nan_pose = pose;
  nan_pose[4].y = std::nanf("");
  auto inf_pose = pose;
  inf_pose[2].w = INFINITY;
  auto long_pose = pose;
  long_pose[5] = Quat{0.5f, 0.5f, 0.5f, 0.9f};
  auto slightly_long = pose;
  slightly_long[6] = Quat{0, 0, 0, 1.0005f};  // within tolerance: renormalised, not dropped
  std::vector<Quat> short_pose(cmu.size() - 1, kIdentityQuat);
  std::vector<uint8_t> lying = Frame("good", 999, pose);
  {
    // Patch the rotations vector's length to claim more elements than the datagram holds.
    const fb::SourceFrame* f = fb::GetSourceFrame(lying.data());
    const size_t length_at =
        reinterpret_cast<uintptr_t>(f->rotations()) - reinterpret_cast<uintptr_t>(lying.data());
    ASSERT_LT(length_at + 4, lying.size());
    uint32_t big = 100000;
    std::memcpy(lying.data() + length_at, &big, 4);
  }
  std::vector<uint8_t> wrong_id = good_frame();
  std::memcpy(wrong_id.data() + 4, "XXXX", 4);
  std::vector<uint8_t> random(300);
  std::mt19937 rng(3);
  for (auto& b : random) b = static_cast<uint8_t>(rng());
  std::vector<uint8_t> truncated = good_frame();
  truncated.resize(truncated.size() / 2);
  std::vector<uint8_t> oversize(kMaxDatagram + 10, 0);
  std::vector<uint8_t> nan_root = Frame("good", 1000, pose, Vec3(NAN, 0, 0));

  struct Case {
    const char* name;
    std::vector<uint8_t> datagram;
    DropReason reason;
  };
  std::vector<Case> ingress = {
      {"empty", {}, DropReason::kEmpty},
      {"three bytes", {1, 2, 3}, DropReason::kTooShort},
      {"oversize", oversize, DropReason::kTooLarge},
      {"wrong identifier", wrong_id, DropReason::kUnknownIdentifier},
      {"random bytes", random, DropReason::kUnknownIdentifier},
      {"truncated frame", truncated, DropReason::kMalformed},
      {"vector length that lies", lying, DropReason::kMalformed},
      {"unknown stream", Frame("nobody", 1, pose), DropReason::kUnknownStream},
      {"wrong joint count", Frame("good", 2000, short_pose), DropReason::kJointCountMismatch},
      {"NaN rotation", Frame("good", 2001, nan_pose), DropReason::kNonFinite},
      {"infinite rotation", Frame("good", 2002, inf_pose), DropReason::kNonFinite},
      {"NaN root position", nan_root, DropReason::kNonFinite},
      {"unnormalised rotation", Frame("good", 2003, long_pose), DropReason::kNotNormalized},
      {"subscription sent to ingress", Subscribe("good", "humanik"), DropReason::kWrongPort},
      {"bad skeleton announcement", {}, DropReason::kBadSkeleton},
  };
  {
    // A skeleton with a cycle cannot even be expressed as parents-first; a non-unit rest rotation can.
    Skeleton bad = cmu;
    flatbuffers::FlatBufferBuilder b;
    auto name = b.CreateString("bad");
    std::vector<flatbuffers::Offset<fb::Joint>> joints;
    const fb::Quat rest(0, 0, 0, 3);
    joints.push_back(fb::CreateJoint(b, b.CreateString("Hips"), -1, nullptr, &rest));
    auto skeleton = fb::CreateSkeleton(b, name, b.CreateVector(joints));
    b.Finish(fb::CreateSkeletonAnnouncement(b, b.CreateString("good2"), 1, skeleton), fb::SkeletonAnnouncementIdentifier());
    ingress.back().datagram = Bytes(b);
  }
  for (Case& c : ingress) {
    const size_t before = h.drops(c.reason);
    const size_t frames_before = Frames(h).size();
    h.Ingress({c.datagram, good_frame()});
    EXPECT_EQ(h.drops(c.reason), before + 1) << c.name;
    EXPECT_EQ(Frames(h).size(), frames_before + 1) << c.name << ": the good stream must keep flowing";
  }
  // Stale and duplicate.
  h.Ingress({good_frame()});
  const uint64_t newest = sequence;
  h.Ingress({Frame("good", newest, pose)});
  EXPECT_EQ(h.drops(DropReason::kDuplicate), 1u);
  h.Ingress({Frame("good", newest - 5, pose)});
  EXPECT_EQ(h.drops(DropReason::kStale), 1u);
  // Within tolerance: renormalised and sent.
  const size_t frames_before = Frames(h).size();
  h.Ingress({Frame("good", ++sequence, slightly_long)});
  EXPECT_EQ(Frames(h).size(), frames_before + 1);

  // Control port: malformed subscription, unknown rig, no target, heartbeat for nobody, frame on the
  // wrong port, a subscribe flood.
  std::vector<uint8_t> malformed = Subscribe("good", "humanik");
  malformed.resize(malformed.size() - 7);
  const size_t bad_before = h.drops(DropReason::kMalformed);
  h.Control(malformed, h.client);
  EXPECT_EQ(h.drops(DropReason::kMalformed), bad_before + 1);
  h.Control(Subscribe("good", "no-such-rig"), net::Endpoint::LoopbackV4(41000));
  EXPECT_EQ(h.drops(DropReason::kBadSubscription), 1u);
  EXPECT_NE(Acks(h).back().message.find("no character named 'no-such-rig'"), std::string::npos) << Acks(h).back().message;
  h.Control(Subscribe("good", ""), net::Endpoint::LoopbackV4(41001));
  EXPECT_EQ(h.drops(DropReason::kBadSubscription), 2u);
  h.Control(Subscribe("good", "humanik", 1, SubscriptionAction::kHeartbeat), net::Endpoint::LoopbackV4(41002));
  EXPECT_EQ(h.drops(DropReason::kUnknownSubscription), 1u);
  h.Control(good_frame(), h.client);
  EXPECT_EQ(h.drops(DropReason::kWrongPort), 2u);
  const net::Endpoint flooder = net::Endpoint::LoopbackV4(42000);
  for (int i = 0; i < 100; ++i) h.Control(Subscribe("good", "humanik", static_cast<uint64_t>(i)), flooder.WithPort(static_cast<uint16_t>(42000)));
  EXPECT_GE(h.drops(DropReason::kSubscriptionLimit), 80u);  // over the request rate, dropped without an answer
  h.RunBuilds();
  EXPECT_LE(h.engine.subscriber_count(), 2u);  // the flood became at most one subscription

  // The good stream still flows after all of it.
  const size_t frames_end = Frames(h).size();
  h.Ingress({good_frame()});
  EXPECT_GE(Frames(h).size(), frames_end + 1);
}

TEST(Engine, HeartbeatsKeepSubscriptionsAliveAndSilenceExpiresThem) {
  ServerConfig config = DefaultServerConfig();
  config.subscription_expiry_ms = 300;
  config.heartbeat_interval_ms = 100;
  Harness h(config);
  h.Ingress({Announcement("mocap", Cmu())});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  EXPECT_EQ(h.engine.subscriber_count(), 1u);
  for (int i = 0; i < 10; ++i) {
    h.now += 100 * kMs;
    h.Control(Subscribe("mocap", "", 1, SubscriptionAction::kHeartbeat), h.client);
    h.Tick();
  }
  EXPECT_EQ(h.engine.subscriber_count(), 1u);
  h.now += 301 * kMs;
  h.Tick();
  EXPECT_EQ(h.engine.subscriber_count(), 0u);
  // Unsubscribe ends one at once.
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  EXPECT_EQ(h.engine.subscriber_count(), 1u);
  h.Control(Subscribe("mocap", "", 1, SubscriptionAction::kUnsubscribe), h.client);
  EXPECT_EQ(h.engine.subscriber_count(), 0u);
}

TEST(Engine, StreamsGoStaleAndARestartedSenderIsRecognised) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 100, pose)});
  h.now += 2000 * kMs;
  h.Tick();
  ASSERT_EQ(h.Snapshot().streams.size(), 1u);
  EXPECT_TRUE(h.Snapshot().streams[0].stale);
  // The sender restarts: new session, sequence from 1 again.
  h.Ingress({Frame("mocap", 1, pose, Vec3(0), 8)});
  EXPECT_EQ(h.Snapshot().streams[0].restarts, 1u);
  EXPECT_FALSE(h.Snapshot().streams[0].stale);
  EXPECT_EQ(h.drops(DropReason::kStale), 0u);
}

TEST(Engine, ANewSkeletonRebuildsEveryRigOfTheStream) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 1, pose)});
  ASSERT_EQ(Frames(h).size(), 1u);
  const uint32_t generation = Frames(h)[0]->retarget_generation();
  // Repeating the same announcement costs nothing and changes nothing.
  h.Ingress({Announcement("mocap", cmu)});
  EXPECT_TRUE(h.builds.empty());
  // A different skeleton (the iPi one) replaces it: frames of the old size are refused until the
  // source sends the new one, and the rig is rebuilt.
  const Skeleton ipi = std::move(LoadCharacter(test::BuiltinCharacter("ipi.bvh"), SkeletonOnly()).value().skeleton);
  h.Ingress({Announcement("mocap", ipi)});
  ASSERT_EQ(h.builds.size(), 1u);
  h.RunBuilds();
  h.Ingress({Frame("mocap", 2, pose)});
  EXPECT_EQ(h.drops(DropReason::kJointCountMismatch), 1u);
  const std::vector<Quat> ipi_pose(ipi.size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 3, ipi_pose)});
  ASSERT_EQ(Frames(h).size(), 2u);
  EXPECT_NE(Frames(h)[1]->retarget_generation(), generation);
}

TEST(Engine, StatsRequestIsAnswered) {
  Harness h;
  flatbuffers::FlatBufferBuilder b;
  native::BuildStatsRequest(b, 77);
  h.Control(Bytes(b), h.client);
  ASSERT_FALSE(h.sent.empty());
  ASSERT_EQ(native::Inspect(h.sent.back()).kind, native::MessageKind::kStats);
  const StatsInfo stats = native::ReadStats(*fb::GetStats(h.sent.back().data()));
  EXPECT_EQ(stats.request_id, 77u);
  EXPECT_EQ(stats.datagrams_in, 1u + h.challenges_answered);
}


// --- Shared outputs ---------------------------------------------------------------------------------

TEST(Engine, IdenticalSubscribersShareOneKernelRunAndOneDatagram) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  const net::Endpoint a = net::Endpoint::LoopbackV4(41001), b = net::Endpoint::LoopbackV4(41002);
  h.Control(Subscribe("mocap", "humanik"), a);
  h.Control(Subscribe("mocap", "humanik"), b);
  EXPECT_EQ(h.builds.size(), 1u) << "one build for both";
  h.RunBuilds();
  ASSERT_EQ(Acks(h).size(), 2u);
  EXPECT_EQ(Acks(h)[0].status, AckStatus::kOk);
  EXPECT_EQ(Acks(h)[1].status, AckStatus::kOk);
  EXPECT_EQ(h.engine.subscriber_count(), 2u);
  EXPECT_EQ(h.engine.output_count(), 1u);

  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  pose[3] = FromGlm(glm::angleAxis(0.5, glm::dvec3(1, 0, 0)));
  h.sent.clear();
  const uint64_t runs = h.engine.stats().kernel_runs;
  h.Ingress({Frame("mocap", 1, pose)});
  EXPECT_EQ(h.engine.stats().kernel_runs, runs + 1);
  EXPECT_EQ(h.out.counts().frames_out, 2u);
  ASSERT_EQ(h.sent.size(), 2u);
  EXPECT_EQ(h.sent[0], h.sent[1]) << "the same bytes to each address";

  // Other options are another output: computed and sent on their own.
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, false), net::Endpoint::LoopbackV4(41003));
  h.RunBuilds();
  EXPECT_EQ(h.engine.output_count(), 2u);
  h.sent.clear();
  h.Ingress({Frame("mocap", 2, pose)});
  EXPECT_EQ(h.engine.stats().kernel_runs, runs + 3);
  const auto frames = Frames(h);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_NE(frames[0]->retarget_generation(), frames[2]->retarget_generation());
}

TEST(Engine, AnotherDeliveryIsAnotherOutputAndTheSameOneIsShared) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), net::Endpoint::LoopbackV4(41001));
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::ClockDelivery(90, 1)), net::Endpoint::LoopbackV4(41002));
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::ClockDelivery(90, 1)), net::Endpoint::LoopbackV4(41003));
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::PredictDelivery(1)), net::Endpoint::LoopbackV4(41004));
  h.RunBuilds();
  EXPECT_EQ(h.engine.subscriber_count(), 4u);
  EXPECT_EQ(h.engine.output_count(), 3u) << "latest, clock 90 (shared by two), predict 1";
  // On arrival only latest and predict send; the clock sends on its ticks, to both of its subscribers.
  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.sent.clear();
  h.Ingress({Frame("mocap", 1, pose)});
  EXPECT_EQ(h.sent.size(), 2u);
  ASSERT_NE(h.engine.NextClockDeadline(), 0u);
  h.sent.clear();
  h.OnClock(h.engine.NextClockDeadline() + 1'000'000);
  EXPECT_EQ(h.sent.size(), 2u);
  EXPECT_EQ(h.sent[0], h.sent[1]) << "one clock output, the same bytes to each address";
}

// Each frame 21 ms old on arrival (1 ms from capture to send, 20 ms on the network), its send time on a
// clock the server's agrees with: predict auto stamps it for 21 ms plus the declared display latency
// past its capture; a frame whose send time is not believable (over a second old) adds nothing measured.
TEST(Engine, PredictAutoAimsEachFrameAtItsAgePlusTheDisplayLatency) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::PredictAutoDelivery(5)), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const auto frame = [&](uint64_t sequence, uint64_t capture, uint64_t send) {
    flatbuffers::FlatBufferBuilder b;
    native::BuildSourceFrame(b, {"mocap", sequence, 7, capture, send, Vec3(0)}, pose);
    h.sent.clear();
    h.Ingress({Bytes(b)});
    const auto frames = Frames(h);
    return frames.size() == 1 ? static_cast<int64_t>(frames[0]->pose_time_ns() - capture) : int64_t{-1};
  };
  for (uint64_t i = 1; i <= 5; ++i) {
    h.now += 10 * kMs;
    EXPECT_EQ(frame(i, h.now - 21 * kMs, h.now - 20 * kMs), static_cast<int64_t>(26 * kMs)) << i;
  }
  Harness unmeasured;
  unmeasured.Ingress({Announcement("mocap", cmu)});
  unmeasured.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::PredictAutoDelivery(5)),
                     unmeasured.client);
  unmeasured.RunBuilds();
  flatbuffers::FlatBufferBuilder b;
  native::BuildSourceFrame(b, {"mocap", 1, 7, unmeasured.now - 2'000 * kMs, unmeasured.now - 2'000 * kMs, Vec3(0)}, pose);
  unmeasured.Ingress({Bytes(b)});
  ASSERT_EQ(Frames(unmeasured).size(), 1u);
  EXPECT_EQ(Frames(unmeasured)[0]->pose_time_ns() - (unmeasured.now - 2'000 * kMs), 5 * kMs);
}

TEST(Engine, AClockSkipsTheTicksItMissedAndStopsWhenItsStreamIsStale) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::ClockDelivery(100, 1)), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 1, pose)});
  const auto tick = [&](uint64_t at) {
    h.sent.clear();
    h.now = at;  // sent as soon as made
    h.OnClock(at);
    return h.sent.size();
  };
  const uint64_t start = h.now;
  EXPECT_EQ(tick(start), 1u);  // a clock that has not ticked is due at once
  const uint64_t next = h.engine.NextClockDeadline();
  EXPECT_EQ(next, start + 10 * kMs);
  EXPECT_EQ(tick(next - 1), 0u) << "not before its deadline";
  EXPECT_EQ(tick(next), 1u);
  // The loop was away for 55 ms: one frame, not five, and the next deadline keeps the clock's phase.
  EXPECT_EQ(tick(next + 55 * kMs), 1u);
  EXPECT_EQ(h.engine.NextClockDeadline(), next + 60 * kMs);
  // The server stage counts from the tick, not from the frame's arrival 65 ms before.
  EXPECT_LT(h.out.counts().server.max(), kMs);
  // No frame for stream_timeout_ms: the stream is stale and its clock stops.
  h.now += 2'000 * kMs;
  h.Tick();
  EXPECT_EQ(h.engine.NextClockDeadline(), 0u);
  EXPECT_EQ(tick(h.now), 0u);
  h.Ingress({Frame("mocap", 2, pose)});  // and starts again with the stream
  EXPECT_NE(h.engine.NextClockDeadline(), 0u);
}

std::vector<uint8_t> FrameWithTimecode(uint64_t sequence, std::span<const Quat> rotations, std::optional<timing::Timecode> timecode) {
  flatbuffers::FlatBufferBuilder b;
  native::BuildSourceFrame(b, {"mocap", sequence, 7, 10, 20, Vec3(0.0f)}, rotations, timecode);
  return Bytes(b);
}

ServerConfig WithTimecode(const char* rate) {
  ServerConfig config = DefaultServerConfig();
  config.timecode = timing::ParseTimecodeRate(rate, false).value();
  return config;
}

std::string TimecodeOf(const fb::TargetFrame* frame) {
  const std::optional<timing::Timecode> t = native::FromWire(frame->timecode());
  return t ? timing::FormatTimecode(*t) + " at " + timing::FormatTimecodeRate(t->rate) : "none";
}

constexpr uint64_t kHourNs = 3'600'000 * kMs;

TEST(Engine, WithoutATimecodeSettingFramesCarryNone) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({FrameWithTimecode(1, pose, timing::Timecode{1, 2, 3, 4, {}})});
  ASSERT_EQ(Frames(h).size(), 1u);
  EXPECT_EQ(Frames(h)[0]->timecode(), nullptr);
  // The frame's bytes have no room for one: the encoder lays out what it did before timecode.
  Harness with(WithTimecode("25"));
  with.Ingress({Announcement("mocap", cmu)});
  with.Control(Subscribe("mocap", "humanik"), with.client);
  with.RunBuilds();
  with.Ingress({FrameWithTimecode(1, pose, std::nullopt)});
  ASSERT_EQ(Frames(with).size(), 1u);
  EXPECT_NE(Frames(with)[0]->timecode(), nullptr);
  EXPECT_GT(with.sent.back().size(), h.sent.back().size());
}

TEST(Engine, AReloadThatTurnsTimecodeOnOrOffRebuildsTheOutputs) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const auto labelled = [&](uint64_t sequence) {
    h.sent.clear();
    h.Ingress({FrameWithTimecode(sequence, pose, std::nullopt)});
    EXPECT_EQ(Frames(h).size(), 1u);
    return !Frames(h).empty() && Frames(h)[0]->timecode() != nullptr;
  };
  EXPECT_FALSE(labelled(1));
  h.Reconfigure(WithTimecode("25"));
  h.RunBuilds();
  EXPECT_TRUE(labelled(2));
  h.Reconfigure(DefaultServerConfig());
  h.RunBuilds();
  EXPECT_FALSE(labelled(3));
}

TEST(Engine, AFrameCarriesTheSourcesTimecodeElseItsArrivalsOnTheServerClock) {
  Harness h(WithTimecode("25"));
  // The server clock reads 10:00:00.040 (UTC) at h.now: the second frame of 10:00:00 at 25.
  h.wall_minus_local = static_cast<int64_t>(10 * kHourNs + 40 * kMs) - static_cast<int64_t>(h.now);
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const auto sent = [&](std::vector<uint8_t> frame) {
    h.sent.clear();
    h.Ingress({std::move(frame)});
    EXPECT_EQ(Frames(h).size(), 1u);
    return Frames(h).empty() ? "no frame" : TimecodeOf(Frames(h)[0]);
  };
  // The source's, counting at the server's rate where it says none (NatNet's), or converted from its own.
  EXPECT_EQ(sent(FrameWithTimecode(1, pose, timing::Timecode{1, 2, 3, 4, {}})), "01:02:03:04 at 25");
  EXPECT_EQ(sent(FrameWithTimecode(2, pose, timing::Timecode{1, 2, 3, 49, {50, 1}})), "01:02:03:24 at 25");
  // None, or one that is no label at its rate: the arrival's on the server clock.
  EXPECT_EQ(sent(FrameWithTimecode(3, pose, std::nullopt)), "10:00:00:01 at 25");
  EXPECT_EQ(sent(FrameWithTimecode(4, pose, timing::Timecode{1, 2, 3, 25, {}})), "10:00:00:01 at 25");
  h.now += 40 * kMs;
  EXPECT_EQ(sent(FrameWithTimecode(5, pose, std::nullopt)), "10:00:00:02 at 25");
}

TEST(Engine, AClockFrameCarriesItsTicksTimecodeNotTheSources) {
  Harness h(WithTimecode("25"));
  h.wall_minus_local = static_cast<int64_t>(10 * kHourNs) - static_cast<int64_t>(h.now);  // h.now is 10:00:00.000
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::ClockDelivery(100, 1)), h.client);
  h.RunBuilds();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({FrameWithTimecode(1, pose, timing::Timecode{1, 2, 3, 4, {}})});
  const uint64_t start = h.now;
  const auto tick = [&](uint64_t at) {
    h.sent.clear();
    h.now = at;
    h.OnClock(at);
    EXPECT_EQ(Frames(h).size(), 1u);
    return Frames(h).empty() ? "no frame" : TimecodeOf(Frames(h)[0]);
  };
  EXPECT_EQ(tick(start), "10:00:00:00 at 25");
  EXPECT_EQ(tick(start + 30 * kMs), "10:00:00:00 at 25");
  EXPECT_EQ(tick(start + 40 * kMs), "10:00:00:01 at 25");
  EXPECT_EQ(tick(start + kHourNs), "11:00:00:00 at 25");
}

// The rotation a fraction `s` of the way from `a` to `b`, the short way: the textbook formula in
// double, sharing no code with the server's.
Quat ShortSlerp(const Quat& a, const Quat& b, double s) {
  const glm::dquat qa = glm::normalize(ToGlmD(a));
  glm::dquat qb = glm::normalize(ToGlmD(b));
  if (glm::dot(qa, qb) < 0) qb = -qb;
  // The half angle from the chord, which keeps its digits where acos of a dot product near 1 does not.
  const double theta = 2.0 * std::asin(std::min(1.0, glm::length(qb - qa) / 2.0));
  if (theta < 1e-12) return a;
  const glm::dquat q = qa * (std::sin((1 - s) * theta) / std::sin(theta)) + qb * (std::sin(s * theta) / std::sin(theta));
  return FromGlm(glm::normalize(q));
}

// A clock output's frame is the interpolation of the retargeted frames around its instant, on every
// joint, from the first tick on. humanik's Spine reads CMU's LowerBack and Spine, its Head Neck1 and
// Head: slerping each source joint and multiplying is not the slerp of the product.
TEST(Engine, ClockFramesInterpolateTheRetargetedFramesOnEveryJoint) {
  const Result<BvhFile> capture = LoadBvh(test::Capture("01_01.bvh"));
  ASSERT_TRUE(capture.ok()) << capture.message();
  const Skeleton& cmu = capture->skeleton;
  Harness h;
  const Skeleton& humanik = *h.engine.config().characters.at("humanik");
  const Retarget offline = BuildRetarget(cmu, humanik, RetargetOptions{}, "test").value();
  ASSERT_FALSE(offline.table.chains.empty()) << "the case needs joints driven by a product of source joints";
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::ClockDelivery(90, 1)), h.client);
  h.RunBuilds();

  // 120 fps on the server's own clock (capture = receive), ticks at 90 Hz between the frames.
  const uint64_t period = 8'333'333, start = h.now;
  std::vector<std::vector<Quat>> retargeted;
  std::vector<Vec3> roots;
  size_t ticks = 0, interpolated = 0;
  double worst = 0, worst_root = 0;
  for (size_t f = 0; f < 120; ++f) {
    h.now = start + f * period;
    std::vector<Quat> target(humanik.size());
    Vec3 root(0.0f);
    RetargetJob{&offline.table, capture->motion.Frame(f), capture->motion.root_positions[f], target, &root}.Run();
    retargeted.push_back(std::move(target));
    roots.push_back(root);
    flatbuffers::FlatBufferBuilder b;
    native::BuildSourceFrame(b, {"mocap", f + 1, 7, h.now, h.now, capture->motion.root_positions[f]}, capture->motion.Frame(f));
    h.Ingress({Bytes(b)});
    for (uint64_t due = h.engine.NextClockDeadline(); due != 0 && std::max(due, h.now) < h.now + period;
         due = h.engine.NextClockDeadline()) {
      h.sent.clear();
      h.OnClock(std::max(due, h.now));
      const std::vector<const fb::TargetFrame*> frames = Frames(h);
      ASSERT_EQ(frames.size(), 1u);
      ++ticks;
      // Where the stamped instant lies among the frames sent so far.
      const double at = static_cast<double>(static_cast<int64_t>(frames[0]->pose_time_ns()) - static_cast<int64_t>(start)) /
                        static_cast<double>(period);
      ASSERT_GE(at, -2.5) << "at most the default period (1/60 s) before the first frame";
      ASSERT_LE(at, static_cast<double>(f)) << "the instant is never past the newest frame here (delay 1)";
      const size_t a = at <= 0 ? 0 : std::min(static_cast<size_t>(at), f);
      const double s = at <= 0 ? 0 : at - static_cast<double>(a);
      interpolated += s > 0;
      const size_t b_index = std::min(a + 1, f);
      const std::span<const Quat> got = native::Rotations(*frames[0]);
      ASSERT_EQ(got.size(), humanik.size());
      for (size_t j = 0; j < got.size(); ++j) {
        const double e = AngleBetween(got[j], ShortSlerp(retargeted[a][j], retargeted[b_index][j], s));
        worst = std::max(worst, e);
      }
      const Vec3 want_root = roots[a] + (roots[b_index] - roots[a]) * static_cast<float>(s);
      worst_root = std::max(worst_root, static_cast<double>(glm::length(native::ToVec3(frames[0]->root_position()) - want_root)));
    }
  }
  EXPECT_GT(ticks, 85u);
  EXPECT_GT(interpolated, ticks / 2);
  EXPECT_LT(worst, 1e-6) << "radians, the worst joint of any tick";
  EXPECT_LT(worst_root, 1e-4) << "target units";
}

// With contacts on, a clock output's frame is the interpolation of the contacts pass's frames (the
// offline retarget with contacts) around its instant: the timeline holds the corrected legs.
TEST(Engine, ClockFramesWithContactsInterpolateTheOfflineRetargetWithContacts) {
  Harness h;
  const ContactsCase c;
  h.Ingress({Announcement("mocap", c.capture.skeleton)});
  h.Control(c.Subscription(timing::ClockDelivery(90, 1)), h.client);
  h.RunBuilds();

  constexpr size_t kFrames = 240;
  const Motion want = c.Offline(0, kFrames);
  const uint64_t start = h.now;
  std::vector<int64_t> times;  // each frame's instant, as the player stamps it
  for (size_t f = 0; f < kFrames; ++f) times.push_back(static_cast<int64_t>(start) + contacts::FrameTimeNs(f, c.capture.motion.frame_time));
  size_t ticks = 0, interpolated = 0;
  double worst = 0;
  for (size_t f = 0; f < kFrames; ++f) {
    h.now = static_cast<uint64_t>(times[f]);  // the server's clock is the capture's: capture = receive
    h.Ingress({c.Played(f, f + 1, 7, start, 0)});
    const uint64_t next = f + 1 < kFrames ? static_cast<uint64_t>(times[f + 1]) : h.now + 8'333'333;
    for (uint64_t due = h.engine.NextClockDeadline(); due != 0 && std::max(due, h.now) < next; due = h.engine.NextClockDeadline()) {
      h.sent.clear();
      h.OnClock(std::max(due, h.now));
      const std::vector<const fb::TargetFrame*> frames = Frames(h);
      ASSERT_EQ(frames.size(), 1u);
      const int64_t at = static_cast<int64_t>(frames[0]->pose_time_ns());
      if (at < times[0] || at > times[f]) continue;  // held before the first frame, or past the newest
      ++ticks;
      const size_t a = static_cast<size_t>(std::upper_bound(times.begin(), times.begin() + static_cast<ptrdiff_t>(f) + 1, at) - times.begin()) - 1;
      const size_t b = std::min(a + 1, f);
      const double s = b == a ? 0.0 : static_cast<double>(at - times[a]) / static_cast<double>(times[b] - times[a]);
      interpolated += s > 0;
      const std::span<const Quat> got = native::Rotations(*frames[0]);
      ASSERT_EQ(got.size(), want.joint_count);
      for (size_t j = 0; j < got.size(); ++j) worst = std::max(worst, AngleBetween(got[j], ShortSlerp(want.Frame(a)[j], want.Frame(b)[j], s)));
    }
  }
  EXPECT_GT(ticks, 150u);
  EXPECT_GT(interpolated, ticks / 2);
  EXPECT_LT(worst, 1e-6) << "radians, the worst joint of any tick";
}

// 744 proven subscribers on 12 hosts, each asking for a 1000 Hz clock of its own (another delay each),
// would cost 16 million joints a second if all were served. The clock budgets hold them to theirs, in all
// and per host, and a live subscriber of the stream keeps every frame while the clocks run.
TEST(Engine, ClockDeliveriesAreBoundedInAllAndPerHost) {
  const size_t hosts = 12, per_host = 62;
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);  // the live subscriber
  h.RunBuilds();
  for (size_t i = 0; i < hosts * per_host; ++i) {
    h.now += 25 * kMs;  // within each host's request budget
    const std::string host = "127.0.1." + std::to_string(1 + i / per_host);
    const net::Endpoint from = net::Endpoint::Parse(host + ":" + std::to_string(45000 + i % per_host)).value();
    h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kSubscribe, true, timing::ClockDelivery(1000, 0.01 * static_cast<double>(i))),
              from);
    h.RunBuilds();
  }
  const EngineConfig& config = h.engine.config();
  const double per_output = 1000.0 * static_cast<double>(std::max<size_t>(config.characters.at("humanik")->size(), kMinClockJoints));
  const size_t clocks = h.engine.output_count() - 1;
  EXPECT_EQ(clocks, static_cast<size_t>(config.max_clock_joint_rate / per_output));
  EXPECT_EQ(h.drops(DropReason::kSubscriptionLimit), hosts * per_host - clocks);
  size_t per_host_refusals = 0, total_refusals = 0;
  for (const AckInfo& ack : Acks(h)) {
    per_host_refusals += ack.message.find("(max_clock_joint_rate_per_host)") != std::string::npos;
    total_refusals += ack.message.find("(max_clock_joint_rate)") != std::string::npos;
  }
  EXPECT_GT(per_host_refusals, 0u);
  EXPECT_GT(total_refusals, 0u);
  EXPECT_EQ(per_host_refusals + total_refusals, hosts * per_host - clocks);

  // One second of the stream at 120 fps, every clock tick in between served.
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.sent.clear();
  size_t live = 0, clock_frames = 0;
  const uint64_t start = h.now;
  for (uint64_t f = 0; f < 120; ++f) {
    h.now = start + f * 8'333'333;
    h.Ingress({Frame("mocap", f + 1, pose)});
    for (uint64_t due = h.engine.NextClockDeadline(); due != 0 && std::max(due, h.now) < h.now + 8'333'333;
         due = h.engine.NextClockDeadline()) {
      h.OnClock(std::max(due, h.now));
    }
    for (size_t i = 0; i < h.sent.size(); ++i) ++(h.sent_to[i] == h.client ? live : clock_frames);
    h.sent.clear();
  }
  EXPECT_EQ(live, 120u) << "the live subscriber keeps every frame";
  EXPECT_LE(static_cast<double>(clock_frames), config.max_clock_joint_rate / static_cast<double>(kMinClockJoints));
  EXPECT_GE(clock_frames, clocks * 990) << "the clocks that were accepted run";
}

TEST(Engine, ARepeatedSubscribeKeepsItsBuildAndIsAnsweredAgain) {
  Harness h;
  h.Ingress({Announcement("mocap", Cmu())});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.Control(Subscribe("mocap", "humanik"), h.client);  // resent while building
  EXPECT_EQ(h.builds.size(), 1u);
  h.RunBuilds();
  EXPECT_EQ(Acks(h).size(), 1u) << "the build's Ok answers both";
  h.Control(Subscribe("mocap", "humanik"), h.client);  // resent after the Ok was lost
  EXPECT_TRUE(h.builds.empty()) << "nothing to rebuild";
  ASSERT_EQ(Acks(h).size(), 2u);
  EXPECT_EQ(Acks(h)[1].status, AckStatus::kOk);
  EXPECT_EQ(h.engine.output_count(), 1u);
}

TEST(Engine, ASharedOutputLastsAsLongAsItsLastRecipient) {
  ServerConfig config = DefaultServerConfig();
  const net::Endpoint destination = net::Endpoint::LoopbackV4(41100);
  config.destinations.push_back({destination, "mocap", "humanik", {}, FindOutputFormat("native").value(), {}});
  Harness h(std::move(config));
  h.Ingress({Announcement("mocap", Cmu())});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  EXPECT_EQ(h.engine.output_count(), 1u) << "the destination and the subscriber share";
  EXPECT_EQ(h.engine.subscriber_count(), 2u);
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kUnsubscribe), h.client);
  EXPECT_EQ(h.engine.output_count(), 1u);
  h.sent.clear();
  std::vector<Quat> pose(Cmu().size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 1, pose)});
  EXPECT_EQ(Frames(h).size(), 1u) << "the destination still receives";
}

TEST(Engine, EveryStreamDestinationFollowsStreamsAsTheyAppear) {
  ServerConfig config = DefaultServerConfig();
  config.destinations.push_back({net::Endpoint::LoopbackV4(41200), kEveryStream, "humanik", {}, FindOutputFormat("native").value(), {}});
  Harness h(std::move(config));
  EXPECT_EQ(h.engine.output_count(), 0u);
  h.Ingress({Announcement("one", Cmu()), Announcement("two", Cmu())});
  h.RunBuilds();
  EXPECT_EQ(h.engine.output_count(), 2u);
  std::vector<Quat> pose(Cmu().size(), kIdentityQuat);
  h.Ingress({Frame("one", 1, pose), Frame("two", 1, pose)});
  const auto frames = Frames(h);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_NE(frames[0]->stream()->str(), frames[1]->stream()->str());
}


// SIGHUP rereads the configuration from disk: every character is a new object, equal to the running one.
TEST(Engine, AReloadWithAnUnchangedConfigurationRebuildsNothing) {
  auto configured = [] {
    ServerConfig config = DefaultServerConfig();
    config.destinations.push_back({net::Endpoint::LoopbackV4(41300), "mocap", "humanik", {}, FindOutputFormat("native").value(), {}});
    config.destinations.push_back({net::Endpoint::LoopbackV4(41301), kEveryStream, "humanik", {}, FindOutputFormat("native").value(), {}});
    config.stream_skeletons["mocap"] = "cmu";
    return config;
  };
  Harness h(configured());
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  ASSERT_EQ(h.engine.output_count(), 1u);
  ASSERT_EQ(h.engine.subscriber_count(), 3u);
  std::vector<Quat> pose(Cmu().size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 1, pose)});
  EXPECT_EQ(Frames(h).size(), 3u) << "one frame to each destination and the subscriber";

  h.Reconfigure(configured());
  EXPECT_TRUE(h.builds.empty()) << "an unchanged configuration rebuilds nothing";
  EXPECT_EQ(h.engine.output_count(), 1u);
  EXPECT_EQ(h.engine.subscriber_count(), 3u);
  h.sent.clear();
  h.Ingress({Frame("mocap", 2, pose)});
  EXPECT_EQ(Frames(h).size(), 3u) << "no destination lost or doubled";

  // A changed character is rebuilt, and a destination taken out of the file stops.
  ServerConfig changed = configured();
  changed.destinations.pop_back();
  const Skeleton& humanik = *changed.characters.at("humanik");
  SkeletonBuilder longer(humanik.name());
  longer.SetAxes(humanik.axes());
  for (Joint j : humanik.joints()) {
    j.offset *= 1.5f;
    longer.Add(std::move(j));
  }
  changed.characters["humanik"] = std::make_shared<const Skeleton>(longer.Build().value());
  h.Reconfigure(std::move(changed));
  EXPECT_EQ(h.builds.size(), 1u) << "the one output to the changed character";
  EXPECT_EQ(h.engine.subscriber_count(), 2u);
  h.RunBuilds();
  h.sent.clear();
  h.Ingress({Frame("mocap", 3, pose)});
  EXPECT_EQ(Frames(h).size(), 2u);
}

// `joints` joints named with 40 characters each, all children of the first: an ack lists every name.
std::shared_ptr<const Skeleton> LongNamedSkeleton(int joints) {
  SkeletonBuilder builder("long_names");
  for (int i = 0; i < joints; ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "a_joint_with_a_rather_long_name_%08d", i);
    builder.Add(name, i == 0 ? "" : "a_joint_with_a_rather_long_name_00000000", Vec3(0, 1, 0));
  }
  return std::make_shared<const Skeleton>(builder.Build().value());
}

TEST(Engine, AnAnswerTooLargeForADatagramBecomesAClearError) {
  // 2000 joints: their names alone are more than one datagram.
  ServerConfig config = DefaultServerConfig();
  config.characters["giant"] = LongNamedSkeleton(2000);
  Harness h(std::move(config));
  h.Ingress({Announcement("mocap", Cmu())});
  h.Control(Subscribe("mocap", "giant"), h.client);
  h.RunBuilds();
  const auto acks = Acks(h);
  ASSERT_EQ(acks.size(), 1u) << "an answer arrives";
  EXPECT_EQ(acks[0].status, AckStatus::kError);
  EXPECT_NE(acks[0].message.find("more than one datagram"), std::string::npos) << acks[0].message;
  for (const auto& d : h.sent) EXPECT_LE(d.size(), kMaxDatagram);
  EXPECT_EQ(h.engine.subscriber_count(), 0u);
  EXPECT_EQ(h.drops(DropReason::kBadSubscription), 1u);
}

// The shell appends a shared key's tag to every datagram it sends: answers leave room for it. 1000
// joints named with 40 characters: their ack fits one datagram, but not one with 32 000 bytes kept free.
TEST(Engine, AnswersLeaveRoomForWhatTheShellAppends) {
  const std::shared_ptr<const Skeleton> skeleton = LongNamedSkeleton(1000);
  for (const size_t trailer : {size_t{0}, size_t{32'000}}) {
    ServerConfig config = DefaultServerConfig();
    config.characters["big"] = skeleton;
    config.datagram_trailer = trailer;
    Harness h(std::move(config));
    h.Ingress({Announcement("mocap", Cmu())});
    h.Control(Subscribe("mocap", "big"), h.client);
    h.RunBuilds();
    const auto acks = Acks(h);
    ASSERT_FALSE(acks.empty()) << trailer;
    if (trailer == 0) {
      EXPECT_EQ(acks.back().status, AckStatus::kOk) << acks.back().message;
    } else {
      EXPECT_EQ(acks.back().status, AckStatus::kError);
      EXPECT_NE(acks.back().message.find("more than one datagram (33507)"), std::string::npos) << acks.back().message;
    }
    for (const auto& d : h.sent) EXPECT_LE(d.size() + trailer, kMaxDatagram) << trailer;
  }
}

net::Endpoint At(const char* text) { return net::Endpoint::Parse(text).value(); }
net::AddressRange Range(const char* text) { return net::AddressRange::Parse(text).value(); }

// Another host (127.0.0.2 here, any address on a studio network) cannot take over a live stream, by
// frames with a session of its own or by announcements; the stream's own host restarting can.
TEST(Engine, AStreamBelongsToTheHostThatAnnouncedIt) {
  Harness h;
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const net::Endpoint attacker = At("127.0.0.2:5000");
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  h.Ingress({Frame("mocap", 1, pose)});
  h.IngressFrom({Frame("mocap", 1'000'000, pose, Vec3(0), 666)}, attacker);
  const Skeleton ipi = std::move(LoadCharacter(test::BuiltinCharacter("ipi.bvh"), SkeletonOnly()).value().skeleton);
  h.IngressFrom({Announcement("mocap", ipi, 666)}, attacker);
  EXPECT_TRUE(h.builds.empty()) << "a foreign announcement rebuilds nothing";
  EXPECT_EQ(h.drops(DropReason::kForeignSource), 2u);
  h.Ingress({Frame("mocap", 2, pose)});
  ASSERT_EQ(Frames(h).size(), 2u) << "the real source is not locked out";
  EXPECT_EQ(Frames(h)[1]->sequence(), 2u);

  // The source restarts on a new port with a new session: once its old socket has been silent for the
  // stream's timeout, the stream is the new one's.
  h.now += 1001 * kMs;
  h.IngressFrom({Frame("mocap", 1, pose, Vec3(0), 8)}, At("127.0.0.1:40999"));
  EXPECT_EQ(Frames(h).size(), 3u);
  EXPECT_EQ(h.Snapshot().streams[0].restarts, 1u);

  // Silent for its timeout, the stream may go to another host.
  h.now += 1001 * kMs;
  h.IngressFrom({Frame("mocap", 1, pose, Vec3(0), 9)}, attacker);
  EXPECT_EQ(Frames(h).size(), 4u);
  h.Ingress({Frame("mocap", 3, pose)});
  EXPECT_EQ(h.drops(DropReason::kForeignSource), 3u) << "and then it is that host's";
}

// network_in is the network's latency: a send time from a replayed recording (minutes old) or another
// host's clock is not counted in it, and the frame itself is taken as any other.
TEST(Engine, NetworkLatencyLeavesOutSendTimesOlderThanASecond) {
  Harness h;
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const auto sent_at = [&](uint64_t sequence, uint64_t send_time_ns) {
    flatbuffers::FlatBufferBuilder b;
    native::BuildSourceFrame(b, {"mocap", sequence, 7, 0, send_time_ns, Vec3(0)}, pose);
    return Bytes(b);
  };
  const auto network_in = [&] {
    for (const StageLatencyInfo& stage : h.Snapshot().latency) {
      if (stage.stage == "network_in") return stage;
    }
    return StageLatencyInfo{};
  };
  h.now = 600'000 * kMs;  // ten minutes of uptime
  h.Ingress({Announcement("mocap", cmu), sent_at(1, h.now - 2 * kMs)});
  EXPECT_EQ(network_in().count, 1u);
  EXPECT_EQ(network_in().max_ns / kMs, 2u);
  h.Ingress({sent_at(2, h.now - 300'000 * kMs)});  // recorded five minutes ago
  EXPECT_EQ(network_in().count, 1u) << "a replayed send time is not network latency";
  EXPECT_EQ(network_in().max_ns / kMs, 2u);
  EXPECT_EQ(h.Snapshot().streams[0].frames, 2u) << "and the frame is taken";
}

// Without a key, anyone may forge the owner's address. One frame from that address on another port,
// with a session of its own, is not the owner: it takes nothing over, and the owner's next frame goes out.
TEST(Engine, AnotherPortOfTheOwnersAddressIsNotTheOwner) {
  Harness h;
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  h.Ingress({Frame("mocap", 1, pose)});
  ASSERT_EQ(Frames(h).size(), 1u);
  const net::Endpoint forged = h.source.WithPort(h.source.port() + 1);
  h.IngressFrom({Frame("mocap", 1, pose, Vec3(0), 666)}, forged);
  h.IngressFrom({Announcement("mocap", cmu, 666)}, forged);
  EXPECT_EQ(h.drops(DropReason::kForeignSource), 2u);
  EXPECT_EQ(h.Snapshot().streams[0].restarts, 0u);
  h.Ingress({Frame("mocap", 2, pose)});
  ASSERT_EQ(Frames(h).size(), 2u) << "the real source is not locked out";
  EXPECT_EQ(Frames(h)[1]->sequence(), 2u);
  EXPECT_EQ(h.drops(DropReason::kStale), 0u);
}

TEST(Engine, ATakeoverHostMayTakeALiveStream) {
  ServerConfig config = DefaultServerConfig();
  config.takeover = {Range("127.0.0.3")};
  Harness h(std::move(config));
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({Announcement("mocap", cmu), Frame("mocap", 1, pose)});
  h.IngressFrom({Frame("mocap", 1, pose, Vec3(0), 50)}, At("127.0.0.2:1"));
  EXPECT_EQ(h.drops(DropReason::kForeignSource), 1u);
  h.IngressFrom({Frame("mocap", 1, pose, Vec3(0), 51)}, At("127.0.0.3:1"));
  EXPECT_EQ(h.drops(DropReason::kForeignSource), 1u) << "the backup machine took it";
  EXPECT_EQ(h.Snapshot().streams[0].frames, 2u);
}

TEST(Engine, AllowlistsDropEveryoneElse) {
  ServerConfig config = DefaultServerConfig();
  config.allow_sources = {Range("10.0.0.0/8"), Range("127.0.0.1")};
  config.allow_subscribers = {Range("192.168.7.0/24")};
  Harness h(std::move(config));
  h.IngressFrom({Announcement("other", Cmu())}, At("127.0.0.2:1"));
  h.Ingress({Announcement("mocap", Cmu())});
  EXPECT_EQ(h.Snapshot().streams.size(), 1u);
  h.Control(Subscribe("mocap", "humanik"), h.client);
  EXPECT_TRUE(h.sent.empty()) << "no answer to an address outside the list";
  EXPECT_EQ(h.drops(DropReason::kNotAllowed), 2u);
  h.Control(Subscribe("mocap", "humanik"), At("192.168.7.9:4000"));
  EXPECT_EQ(h.engine.subscriber_count(), 1u);
}

// Streams cost memory; anyone can invent names. They come only from valid announcements, up to
// max_streams, and are forgotten once nobody sends or listens.
TEST(Engine, StreamsAreBoundedAndForgotten) {
  ServerConfig config = DefaultServerConfig();
  config.max_streams = 4;
  config.stream_forget_ms = 10'000;
  config.stream_skeletons["configured"] = "cmu";  // configured: counted, never forgotten
  config.destinations.push_back({At("127.0.0.1:41400"), kEveryStream, "humanik", {}, FindOutputFormat("native").value(), {}});
  Harness h(std::move(config));
  h.Control(Subscribe("invented", "humanik"), h.client);
  EXPECT_EQ(h.Snapshot().streams.size(), 1u) << "a Subscribe creates no stream";
  ASSERT_EQ(Acks(h).size(), 1u);
  EXPECT_EQ(Acks(h)[0].status, AckStatus::kPending);
  for (int i = 0; i < 10; ++i) h.Ingress({Announcement("stream" + std::to_string(i), Cmu())});
  EXPECT_EQ(h.Snapshot().streams.size(), 4u);
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 7u);

  // The subscription that came first (kept alive by its heartbeats) gets its stream when it is announced.
  for (int i = 0; i < 10; ++i) {
    h.now += 2'000 * kMs;
    h.Control(Subscribe("invented", "", 1, SubscriptionAction::kHeartbeat), h.client);
    h.Tick();
  }
  EXPECT_EQ(h.engine.subscriber_count(), 2u) << "it, and the destination on the configured stream";
  EXPECT_EQ(h.Snapshot().streams.size(), 1u) << "only the configured stream is left";
  h.Ingress({Announcement("invented", Cmu())});
  h.RunBuilds();
  EXPECT_EQ(Acks(h).back().status, AckStatus::kOk);
  const std::vector<Quat> pose(Cmu().size(), kIdentityQuat);
  h.Ingress({Frame("invented", 1, pose)});
  EXPECT_EQ(Frames(h).size(), 2u) << "to the subscriber and the every-stream destination";
  // A stream with a subscriber is kept while the subscription lives.
  for (int i = 0; i < 8; ++i) {
    h.now += 2'000 * kMs;
    h.Control(Subscribe("invented", "", 1, SubscriptionAction::kHeartbeat), h.client);
    h.Tick();
  }
  EXPECT_EQ(h.Snapshot().streams.size(), 2u);
}

// Invented streams filling max_streams hold it only while they send: a new source takes the place of one
// silent for stream_timeout_ms, not stream_forget_ms later.
TEST(Engine, AFullStreamTableTakesANewSourceOnceAnInventedStreamIsSilent) {
  ServerConfig config = DefaultServerConfig();
  config.max_streams = 4;
  Harness h(std::move(config));
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const net::Endpoint flood = At("127.0.0.9:6000");
  for (int i = 0; i < 4; ++i) h.IngressFrom({Announcement("invented" + std::to_string(i), cmu)}, flood);
  h.now += 500 * kMs;
  h.Ingress({Announcement("studio", cmu)});
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 1u) << "while the invented streams are live, none gives way";
  h.now += 501 * kMs;
  h.Ingress({Announcement("studio", cmu)});
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 1u);
  EXPECT_EQ(h.Snapshot().streams.size(), 4u);
  h.Control(Subscribe("studio", "humanik"), h.client);
  h.RunBuilds();
  h.Ingress({Frame("studio", 1, pose)});
  EXPECT_EQ(Frames(h).size(), 1u) << "the new source flows";
}

// Streams a proven client waits for, and streams from a host in allow takeover, come before invented
// ones: they take the place of a live stream nobody subscribes to, while the streams clients subscribe
// to are kept.
TEST(Engine, AStreamAClientWaitsForComesBeforeInventedOnes) {
  ServerConfig config = DefaultServerConfig();
  config.max_streams = 4;
  config.takeover = {Range("10.0.0.2")};
  Harness h(std::move(config));
  const Skeleton cmu = Cmu();
  const std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  const net::Endpoint flood = At("127.0.0.9:6000");
  h.Ingress({Announcement("studio", cmu)});
  h.Control(Subscribe("studio", "humanik"), h.client);
  h.RunBuilds();
  for (int i = 0; i < 10; ++i) h.IngressFrom({Announcement("invented" + std::to_string(i), cmu)}, flood);
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 7u);
  h.Control(Subscribe("stage", "humanik", 2), At("127.0.0.1:40010"));
  ASSERT_EQ(Acks(h).back().status, AckStatus::kPending);
  const auto flood_frames = [&](uint64_t sequence) {
    for (int i = 0; i < 3; ++i) h.IngressFrom({Frame("invented" + std::to_string(i), sequence, pose)}, flood);
  };
  flood_frames(1);  // live: an ordinary newcomer would wait
  h.Ingress({Announcement("stage", cmu)});
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 7u) << "the stream a client waits for got a place";
  h.RunBuilds();
  EXPECT_EQ(Acks(h).back().status, AckStatus::kOk);
  h.now += 10 * kMs;
  flood_frames(2);
  h.IngressFrom({Announcement("backup", cmu)}, At("10.0.0.2:7000"));
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 7u) << "so did the takeover host's";
  h.now += 10 * kMs;
  flood_frames(3);
  h.IngressFrom({Announcement("invented99", cmu)}, flood);
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 8u) << "an invented stream takes no live stream's place";
  std::set<std::string> names;
  for (const auto& s : h.Snapshot().streams) names.insert(s.name);
  EXPECT_EQ(names.count("studio"), 1u) << "the subscribed stream is kept";
  EXPECT_EQ(names.count("stage"), 1u);
  EXPECT_EQ(names.count("backup"), 1u);
  h.Ingress({Frame("studio", 1, pose)});
  h.Ingress({Frame("stage", 1, pose, Vec3(0), 8)});
  EXPECT_EQ(Frames(h).size(), 2u) << "both subscribed streams flow";
}

// With a key, keyed senders (native ones) come before unkeyed ones (a VMC or mocap listener's, which have
// no tag): a keyed stream takes the place of a live unkeyed one nobody subscribes to, and is not given up
// for another keyed newcomer while it is live.
TEST(Engine, AKeyedSendersStreamComesBeforeUnkeyedOnes) {
  ServerConfig config = DefaultServerConfig();
  config.max_streams = 2;
  Harness h(std::move(config));
  const Skeleton cmu = Cmu();
  const net::Endpoint unkeyed = At("127.0.0.9:39539");
  h.IngressFrom({Announcement("vmc:a", cmu), Announcement("vmc:b", cmu)}, unkeyed);
  h.IngressFrom({Announcement("studio", cmu)}, h.source, true);
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 0u) << "the keyed stream got a place";
  h.IngressFrom({Announcement("stage", cmu)}, At("127.0.0.1:40002"), true);
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 0u) << "in place of the other unkeyed stream";
  h.IngressFrom({Announcement("booth", cmu)}, At("127.0.0.1:40003"), true);
  h.IngressFrom({Announcement("vmc:c", cmu)}, unkeyed);
  EXPECT_EQ(h.drops(DropReason::kStreamLimit), 2u) << "no live keyed stream gives way";
  std::set<std::string> names;
  for (const auto& s : h.Snapshot().streams) names.insert(s.name);
  EXPECT_EQ(names, (std::set<std::string>{"studio", "stage"}));
}

// Limits count hosts, not ports: one machine opening many sockets is still one machine.
TEST(Engine, SubscriptionLimitsArePerHost) {
  ServerConfig config = DefaultServerConfig();
  config.max_subscriptions_per_address = 3;
  Harness h(std::move(config));
  h.Ingress({Announcement("mocap", Cmu())});
  for (uint16_t port = 50000; port < 50006; ++port) h.Control(Subscribe("mocap", "humanik"), net::Endpoint::LoopbackV4(port));
  EXPECT_EQ(h.engine.subscriber_count(), 3u);
  EXPECT_EQ(h.drops(DropReason::kSubscriptionLimit), 3u);
  h.Control(Subscribe("mocap", "humanik"), At("127.0.0.5:50000"));
  EXPECT_EQ(h.engine.subscriber_count(), 4u) << "another host has its own allowance";
}

TEST(Engine, StatsAlwaysFitsOneDatagram) {
  ServerConfig config = DefaultServerConfig();
  config.max_streams = 5000;
  Harness h(std::move(config));
  const Skeleton cmu = Cmu();
  for (int i = 0; i < 2000; ++i) {
    char suffix[16];
    std::snprintf(suffix, sizeof suffix, "%05d", i);
    h.Ingress({Announcement(std::string(200, 's') + suffix, cmu)});
  }
  h.Ingress({Announcement(std::string(kMaxStreamName + 1, 'x'), cmu)});
  EXPECT_EQ(h.drops(DropReason::kStreamName), 1u);
  h.sent.clear();
  flatbuffers::FlatBufferBuilder b;
  native::BuildStatsRequest(b, 9);
  h.Control(Bytes(b), h.client);
  ASSERT_EQ(h.sent.size(), 1u);
  EXPECT_LE(h.sent[0].size(), kMaxDatagram);
  ASSERT_EQ(native::Inspect(h.sent[0]).kind, native::MessageKind::kStats);
  const StatsInfo stats = native::ReadStats(*fb::GetStats(h.sent[0].data()));
  EXPECT_EQ(stats.request_id, 9u);
  EXPECT_EQ(stats.streams_total, 2000u);
  EXPECT_GT(stats.streams.size(), 100u);
  EXPECT_LT(stats.streams.size(), 2000u);
}

// Finite but absurd input is refused where it enters, so nothing non-finite can leave: a root position
// past kMaxCoordinate, a root scale past kMaxRootScale, a skeleton offset past kMaxCoordinate.
TEST(Engine, AbsurdValuesNeverLeaveTheServer) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  std::vector<Quat> pose(cmu.size(), kIdentityQuat);
  h.Ingress({Frame("mocap", 1, pose, Vec3(3e38f, 0, 0))});
  EXPECT_EQ(h.drops(DropReason::kOutOfRange), 1u);
  h.Ingress({Frame("mocap", 2, pose, Vec3(0, -2e6f, 0))});
  EXPECT_EQ(h.drops(DropReason::kOutOfRange), 2u);
  EXPECT_TRUE(Frames(h).empty());
  h.Ingress({Frame("mocap", 3, pose, Vec3(0, 9e5f, 0))});  // far, but within range
  ASSERT_EQ(Frames(h).size(), 1u);
  const Vec3 root = native::ToVec3(Frames(h)[0]->root_position());
  EXPECT_TRUE(std::isfinite(root.x) && std::isfinite(root.y) && std::isfinite(root.z));

  // A root scale of 3e38 (finite) is refused with a reason.
  SubscriptionRequest huge;
  huge.stream = "mocap";
  huge.character = "humanik";
  huge.retarget.root_scale = 3e38;
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, huge);
  h.Control(Bytes(b), net::Endpoint::LoopbackV4(41500));
  EXPECT_EQ(Acks(h).back().status, AckStatus::kError);
  EXPECT_NE(Acks(h).back().message.find("root_scale"), std::string::npos) << Acks(h).back().message;

  // A skeleton with a joint 1e30 units from its parent does not validate.
  const Result<Skeleton> built = [&] {
    SkeletonBuilder sb("far");
    for (size_t i = 0; i < cmu.size(); ++i) {
      Joint j = cmu[i];
      if (i == 3) j.offset = Vec3(1e30f, 0, 0);
      sb.Add(std::move(j));
    }
    return sb.Build();
  }();
  ASSERT_FALSE(built.ok());
  EXPECT_NE(built.message().find("more than 1000000 units"), std::string::npos) << built.message();
}

// An action from a newer protocol is not taken for a Subscribe.
TEST(Engine, AnUnknownSubscriptionActionIsDropped) {
  Harness h;
  h.Ingress({Announcement("mocap", Cmu())});
  std::vector<uint8_t> odd = Subscribe("mocap", "humanik");
  {
    flatbuffers::FlatBufferBuilder b;
    b.Finish(fb::CreateSubscription(b, static_cast<fb::SubscriptionAction>(7), b.CreateString("mocap"), 1, b.CreateString("humanik")),
             fb::SubscriptionIdentifier());
    odd = Bytes(b);
  }
  h.Control(odd, h.client);
  EXPECT_EQ(h.drops(DropReason::kBadSubscription), 1u);
  EXPECT_EQ(h.engine.subscriber_count(), 0u);
  EXPECT_TRUE(h.builds.empty());
  EXPECT_TRUE(Acks(h).empty());
}

// --- Address validation -----------------------------------------------------------------------------

// What the engine sent to `to` since `from_index`, in bytes.
size_t BytesSentTo(const Harness& h, const net::Endpoint& to, size_t from_index = 0) {
  size_t n = 0;
  for (size_t i = from_index; i < h.sent.size(); ++i) n += h.sent_to[i] == to ? h.sent[i].size() : 0;
  return n;
}

TEST(Engine, AnUnprovenAddressGetsOnlyAChallengeAtMostThreeTimesItsRequest) {
  Harness h;
  const Skeleton cmu = Cmu();
  h.Ingress({Announcement("mocap", cmu)});
  std::mt19937 rng(11);
  SubscriptionRequest big;
  big.stream = "mocap";
  big.request_id = 5;
  big.target = test::RandomSkeleton(rng, 1024, true, "j");
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, big);
  const std::vector<uint8_t> inline_skeleton = Bytes(b);
  native::BuildStatsRequest(b, 3);
  const std::vector<uint8_t> stats = Bytes(b);
  b.Clear();
  b.Finish(fb::CreateStatsRequest(b), fb::StatsRequestIdentifier());  // the smallest request there is
  const std::vector<uint8_t> tiny_stats = Bytes(b);
  struct Case {
    const char* name;
    std::vector<uint8_t> request;
    bool answered;  // with a Challenge
  };
  const std::vector<Case> cases = {
      {"subscribe by character", Subscribe("mocap", "humanik"), true},
      {"subscribe with a 1024-joint skeleton", inline_skeleton, true},
      {"heartbeat", Subscribe("mocap", "humanik", 1, SubscriptionAction::kHeartbeat), true},
      {"unsubscribe", Subscribe("mocap", "humanik", 1, SubscriptionAction::kUnsubscribe), false},
      {"stats request", stats, true},
      {"the smallest stats request (an empty table)", tiny_stats, true},
  };
  uint16_t port = 42000;
  for (const Case& c : cases) {
    const net::Endpoint victim = net::Endpoint::LoopbackV4(port++);
    const size_t before = h.sent.size(), unproven = h.drops(DropReason::kUnproven);
    h.RawControl(c.request, victim);
    EXPECT_EQ(h.drops(DropReason::kUnproven), unproven + 1) << c.name;
    const size_t out = BytesSentTo(h, victim, before);
    EXPECT_LE(out, 3 * c.request.size()) << c.name;
    EXPECT_EQ(h.sent.size() - before, c.answered ? 1u : 0u) << c.name;
    if (c.answered) {
      EXPECT_TRUE(test::ChallengeTokenOf(h.sent.back()).has_value()) << c.name;
      EXPECT_LE(h.sent.back().size(), 56u) << c.name << ": the size protocol/README.md gives";
    }
  }
  EXPECT_EQ(h.engine.subscriber_count(), 0u) << "nothing is subscribed before the address is proven";
  EXPECT_TRUE(h.builds.empty()) << "and nothing is built";
  const size_t before = h.sent.size();
  h.Ingress({Frame("mocap", 1, std::vector<Quat>(cmu.size(), kIdentityQuat))});
  EXPECT_EQ(h.sent.size(), before) << "no frame goes to an unproven address";
}

TEST(Engine, ATokenIsGoodOnlyForItsAddressAndPortAndForTwoPeriods) {
  ServerConfig config = DefaultServerConfig();
  config.token_period_ms = 1000;
  Harness h(config);
  h.Ingress({Announcement("mocap", Cmu())});
  const net::Endpoint a = net::Endpoint::LoopbackV4(43000), same_host = net::Endpoint::LoopbackV4(43001),
                      other_host = net::Endpoint::Parse("127.0.0.2:43000").value();
  flatbuffers::FlatBufferBuilder b;
  native::BuildStatsRequest(b, 1);
  const std::vector<uint8_t> stats = Bytes(b);
  h.RawControl(stats, a);
  ASSERT_FALSE(h.sent.empty());
  const std::vector<uint8_t> token = test::ChallengeTokenOf(h.sent.back()).value();
  EXPECT_EQ(token.size(), AddressTokens::kSize);
  const auto answer = [&](const net::Endpoint& from) {
    h.RawControl(test::WithToken(stats, token), from);
    return native::Inspect(h.sent.back()).kind;
  };
  EXPECT_EQ(answer(a), native::MessageKind::kStats);
  EXPECT_EQ(answer(same_host), native::MessageKind::kChallenge) << "another port";
  EXPECT_EQ(answer(other_host), native::MessageKind::kChallenge) << "another host";
  std::vector<uint8_t> forged = token;
  forged.back() ^= 1;
  h.RawControl(test::WithToken(stats, forged), a);
  EXPECT_EQ(native::Inspect(h.sent.back()).kind, native::MessageKind::kChallenge) << "a forged MAC";

  // The next period: still served, and a fresh token follows the answer.
  h.now += 1000 * kMs;
  const size_t before = h.sent.size();
  h.RawControl(test::WithToken(stats, token), a);
  ASSERT_EQ(h.sent.size(), before + 2);
  EXPECT_EQ(native::Inspect(h.sent[before]).kind, native::MessageKind::kStats);
  const std::vector<uint8_t> renewed = test::ChallengeTokenOf(h.sent[before + 1]).value();
  EXPECT_NE(renewed, token);
  // Two periods on, the old token is no good, the renewed one is.
  h.now += 1000 * kMs;
  EXPECT_EQ(answer(a), native::MessageKind::kChallenge);
  h.RawControl(test::WithToken(stats, renewed), a);
  EXPECT_EQ(native::Inspect(h.sent[h.sent.size() - 2]).kind, native::MessageKind::kStats);

  // A server run of its own has a key of its own: this server's tokens mean nothing there.
  Harness other(config);
  other.RawControl(test::WithToken(stats, renewed), a);
  EXPECT_EQ(native::Inspect(other.sent.back()).kind, native::MessageKind::kChallenge);
}

TEST(Engine, AProvenSubscriberIsServedAndItsHeartbeatsNeedTheToken) {
  Harness h;
  h.Ingress({Announcement("mocap", Cmu())});
  h.Control(Subscribe("mocap", "humanik"), h.client);
  EXPECT_EQ(h.challenges_answered, 1u);
  h.RunBuilds();
  ASSERT_EQ(Acks(h).size(), 1u);
  EXPECT_EQ(Acks(h)[0].status, AckStatus::kOk);
  // A forged heartbeat (no token) does not keep the subscription alive; the client's own do.
  const std::vector<uint8_t> heartbeat = Subscribe("mocap", "humanik", 1, SubscriptionAction::kHeartbeat);
  for (int i = 0; i < 6; ++i) {
    h.now += 1000 * kMs;
    h.RawControl(heartbeat, h.client);
    h.Tick();
  }
  EXPECT_EQ(h.engine.subscriber_count(), 0u) << "expired: forged heartbeats do not count";
  // A forged Unsubscribe does not end a real subscription.
  h.Control(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  ASSERT_EQ(h.engine.subscriber_count(), 1u);
  h.RawControl(Subscribe("mocap", "humanik", 1, SubscriptionAction::kUnsubscribe), h.client);
  EXPECT_EQ(h.engine.subscriber_count(), 1u);
  h.Control(Subscribe("mocap", "humanik", 1, SubscriptionAction::kUnsubscribe), h.client);
  EXPECT_EQ(h.engine.subscriber_count(), 0u);
}

TEST(Engine, AFloodOfForgedSubscribesBuildsNothingAndReflectsAtMostThreeTimesIt) {
  Harness h;
  h.Ingress({Announcement("mocap", Cmu())});
  std::mt19937 rng(5);
  SubscriptionRequest r;
  r.stream = "mocap";
  r.target = test::RandomSkeleton(rng, 1024, true, "j");
  flatbuffers::FlatBufferBuilder b;
  size_t in = 0;
  const size_t before = h.sent.size();
  for (uint32_t i = 0; i < 1100; ++i) {
    r.request_id = i + 1;
    native::BuildSubscription(b, r);
    // Forged sources: 11 hosts, 100 ports each, as a spoofer on the same network could send.
    const net::Endpoint from = net::Endpoint::Parse("127.0.1." + std::to_string(1 + i % 11) + ":" + std::to_string(20000 + i)).value();
    h.RawControl(Bytes(b), from);
    in += b.GetSize();
  }
  size_t out = 0;
  for (size_t i = before; i < h.sent.size(); ++i) out += h.sent[i].size();
  EXPECT_TRUE(h.builds.empty());
  EXPECT_EQ(h.engine.subscriber_count(), 0u);
  EXPECT_EQ(h.drops(DropReason::kUnproven), 1100u);
  EXPECT_LE(out, 3 * in);
  EXPECT_LE(out, in / 100) << "challenges are small next to 1024-joint requests";
}

TEST(Engine, OutputJointsAndBuildsPerHostAreBounded) {
  ServerConfig config = DefaultServerConfig();
  config.max_output_joints = 3 * 22;  // the stream's own three humanik-sized outputs
  config.max_builds_per_host = 2;
  Harness h(config);
  h.Ingress({Announcement("mocap", Cmu())});
  const auto subscribe = [&](bool align, const std::string& preset, uint16_t port) {
    SubscriptionRequest r;
    r.stream = "mocap";
    r.character = "humanik";
    r.retarget.align_rest_pose = align;
    r.retarget.preset = preset;
    flatbuffers::FlatBufferBuilder b;
    native::BuildSubscription(b, r);
    h.Control(Bytes(b), net::Endpoint::LoopbackV4(port));
    return Acks(h).empty() ? AckInfo{} : Acks(h).back();
  };
  // Builds stay queued (not run) here: the host's third build is refused.
  subscribe(true, "", 44000);
  subscribe(false, "", 44001);
  EXPECT_EQ(h.builds.size(), 2u);
  const AckInfo third = subscribe(true, "cmu:humanik", 44002);
  EXPECT_EQ(third.status, AckStatus::kError);
  EXPECT_NE(third.message.find("max_builds_per_host"), std::string::npos) << third.message;
  EXPECT_GT(third.retry_after_ms, 0u) << "busy, not refused";
  EXPECT_EQ(h.drops(DropReason::kSubscriptionLimit), 1u);
  EXPECT_EQ(h.builds.size(), 2u);
  // Once built, the host may ask again; a shared output costs nothing more.
  h.RunBuilds();
  EXPECT_EQ(subscribe(true, "cmu:humanik", 44002).status, AckStatus::kOk);
  EXPECT_EQ(subscribe(true, "", 44003).status, AckStatus::kOk) << "shares the first output";
  EXPECT_EQ(h.engine.output_count(), 3u);
  // A fourth distinct output would pass max_output_joints.
  SubscriptionRequest r;
  r.stream = "mocap";
  r.character = "humanik";
  r.retarget.align_rest_pose = false;
  r.retarget.preset = "cmu:humanik";
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, r);
  h.Control(Bytes(b), net::Endpoint::Parse("127.0.0.9:44004").value());
  EXPECT_EQ(Acks(h).back().status, AckStatus::kError);
  EXPECT_NE(Acks(h).back().message.find("max_output_joints"), std::string::npos) << Acks(h).back().message;
  EXPECT_EQ(Acks(h).back().retry_after_ms, 0u) << "refused: asking again will not help";
  EXPECT_EQ(h.engine.output_count(), 3u);
  EXPECT_EQ(h.engine.subscriber_count(), 4u);
}

TEST(Engine, WithoutAddressValidationRequestsAreServedAtOnce) {
  ServerConfig config = DefaultServerConfig();
  config.validate_addresses = false;
  Harness h(config);
  h.Ingress({Announcement("mocap", Cmu())});
  h.RawControl(Subscribe("mocap", "humanik"), h.client);
  h.RunBuilds();
  ASSERT_EQ(Acks(h).size(), 1u);
  EXPECT_EQ(Acks(h)[0].status, AckStatus::kOk);
  EXPECT_EQ(h.drops(DropReason::kUnproven), 0u);
}

}  // namespace
}  // namespace animera::engine
