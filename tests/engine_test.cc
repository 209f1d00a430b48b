// SPDX-License-Identifier: MIT
//
// The server engine without sockets (engine_harness.h): subscriptions, frames equal to the offline
// retarget (with contacts too), batches, bad input, heartbeats, stale streams, skeletons, stats.
#include "engine_harness.h"

namespace animera::engine {
namespace {

using namespace harness;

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
  SubscribeHumanik(h, cmu);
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
  SubscribeHumanik(h, cmu);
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
  SubscribeHumanik(h, cmu);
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
  SubscribeHumanik(h, cmu);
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
  SubscribeHumanik(h, cmu);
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
  SubscribeHumanik(h, Cmu());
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
  SubscribeHumanik(h, cmu);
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

}  // namespace
}  // namespace animera::engine
