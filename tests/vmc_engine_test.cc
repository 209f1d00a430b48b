// SPDX-License-Identifier: MIT
//
// VMC through the engine without sockets (vmc_harness.h): the round trip VMC out -> VMC in against the
// direct retarget, malformed input counted while a live stream keeps flowing, a frame lacking a bone, and
// a stream's first frame while its retarget builds.
#include <algorithm>
#include <deque>
#include <limits>

#include "engine/engine.h"
#include "kernel/retarget_job.h"
#include "native_client.h"
#include "oracle.h"
#include "protocols/native/decoder.h"
#include "protocols/native/messages.h"
#include "protocols/vmc/decoder.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "server/config.h"
#include "collecting_transmitter.h"
#include "protocols/registry/output_formats.h"
#include "test_support.h"
#include "vmc_harness.h"

namespace animera {
namespace {

using namespace vmc_harness;

// --- Through the engine -------------------------------------------------------------------------------

struct Harness {
  std::deque<std::unique_ptr<engine::RetargetBuild>> builds;
  engine::Engine engine;
  std::vector<std::vector<uint8_t>> sent;
  std::vector<net::Endpoint> sent_to;
  test::CollectingTransmitter shell;
  engine::Outbox out;

  explicit Harness(engine::EngineConfig config)
      : engine(std::move(config), [this](std::unique_ptr<engine::RetargetBuild> b) { builds.push_back(std::move(b)); }, 1),
        out(shell, engine::OutboxCapacity(engine.config())) {
    shell.now = 2;
    shell.seen = [this](const engine::Outbound& o) {
      sent.emplace_back(o.bytes.begin(), o.bytes.end());
      sent_to.push_back(*o.to);
    };
  }
  void Run(IngressDecoder& decoder, std::vector<std::vector<uint8_t>> datagrams, uint16_t port = 40000) {
    const size_t before = sent.size();
    std::vector<Datagram> batch;
    for (auto& d : datagrams) batch.push_back({d, net::Endpoint::LoopbackV4(port), 2, false, 0});
    engine.OnDatagrams(batch, decoder, 2, out);
    // Control requests, as a client sends them: a Challenge is answered with the request again.
    std::optional<std::vector<uint8_t>> token;
    for (size_t i = before; i < sent.size(); ++i) {
      if (!token) token = test::ChallengeTokenOf(sent[i]);
    }
    if (token && decoder.serves_subscribers()) {
      sent.resize(before);
      sent_to.resize(before);
      for (auto& d : datagrams) d = test::WithToken(d, *token);
      return Run(decoder, std::move(datagrams), port);
    }
    while (!builds.empty()) {
      builds.front()->Run();
      engine.CompleteBuild(std::move(builds.front()), out);
      builds.pop_front();
    }
  }
  std::vector<std::vector<uint8_t>> TakeSent() {
    sent_to.clear();
    return std::exchange(sent, {});
  }
  uint64_t dropped(DropReason r) const { return engine.stats().drops[static_cast<size_t>(r)]; }
};

std::vector<uint8_t> Bytes(const flatbuffers::FlatBufferBuilder& b) { return {b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()}; }

std::vector<uint8_t> SourceFrame(const std::string& stream, uint64_t sequence, std::span<const Quat> pose, Vec3 root) {
  flatbuffers::FlatBufferBuilder b;
  native::BuildSourceFrame(b, {stream, sequence, 9, 0, 0, root}, pose);
  return Bytes(b);
}

std::vector<uint8_t> Subscription(const std::string& stream, const std::string& character, bool align = true) {
  SubscriptionRequest r;
  r.stream = stream;
  r.character = character;
  r.retarget.align_rest_pose = align;
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, r);
  return Bytes(b);
}

std::vector<std::vector<Quat>> TargetFrames(const std::vector<std::vector<uint8_t>>& sent) {
  std::vector<std::vector<Quat>> frames;
  for (const auto& d : sent) {
    if (native::Inspect(d).kind != native::MessageKind::kTargetFrame) continue;
    const std::span<const Quat> r = native::Rotations(*fb::GetTargetFrame(d.data()));
    frames.emplace_back(r.begin(), r.end());
  }
  return frames;
}

// CMU -> VMC out (the unity character) -> VMC in -> HumanIK equals CMU -> HumanIK directly, within
// float32 on the wire, with rest-pose alignment off (both paths hand every mapped joint its source's
// world rotation delta) and on (the intermediate humanoid's aligned rest is what VMC in reads back).
TEST(Vmc, RoundTripThroughVmcEqualsTheDirectRetarget) {
  const CharacterFile cmu = Load(test::Capture("01_01.bvh"));
  const CharacterFile humanik = Load("humanik");
  for (bool align : {false, true}) {
    server::ServerConfig performer_config = server::DefaultServerConfig();
    performer_config.stream_skeletons["mocap"] = "cmu";
    performer_config.characters["cmu"] = std::make_shared<const Skeleton>(cmu.skeleton);
    engine::Destination to_vmc;
    to_vmc.address = net::Endpoint::LoopbackV4(39539);
    to_vmc.stream = "mocap";
    to_vmc.character = "unity";
    to_vmc.retarget.align_rest_pose = align;
    to_vmc.format = FindOutputFormat("vmc").value();
    performer_config.destinations.push_back(to_vmc);
    Harness performer(std::move(performer_config));
    native::Decoder ingress(native::Port::kIngress);
    performer.Run(ingress, {});  // the destination's build

    Harness marionette(server::DefaultServerConfig());
    vmc::Decoder vmc_in({"performer", nullptr});
    native::Decoder control(native::Port::kSubscribers, &DefaultOutputFormat());
    RetargetOptions options;
    options.align_rest_pose = align;
    double worst_local = 0, worst_direction = 0;
    size_t compared = 0;
    std::optional<Retarget> direct;
    std::optional<JointMap> map;
    for (size_t frame = 0; frame < cmu.motion->frame_count(); frame += 11) {
      performer.Run(ingress, {SourceFrame("mocap", frame + 1, cmu.motion->Frame(frame), cmu.motion->root_positions[frame])});
      std::vector<std::vector<uint8_t>> vmc = performer.TakeSent();
      ASSERT_EQ(vmc.size(), 4u) << "one frame of bundles";
      marionette.Run(vmc_in, vmc, 50000);
      if (frame == 0) {
        // The VMC stream is known now; subscribe a HumanIK character to it, then send the frame again.
        marionette.Run(control, {Subscription("performer", "humanik", align)}, 50001);
        marionette.TakeSent();
        marionette.Run(vmc_in, vmc, 50000);
      }
      const std::vector<std::vector<Quat>> got = TargetFrames(marionette.TakeSent());
      ASSERT_EQ(got.size(), 1u) << "frame " << frame;
      if (!direct) {
        map = AutoJointMap(cmu.skeleton, humanik.skeleton);
        direct = BuildRetarget(cmu.skeleton, humanik.skeleton, *map, options).value();
      }
      std::vector<Quat> want(humanik.skeleton.size());
      ASSERT_TRUE((RetargetJob{&direct->table, cmu.motion->Frame(frame), Vec3(0), want, nullptr}.Run()));
      const std::vector<glm::dvec3> gp = test::WorldPositions(humanik.skeleton, test::ToDouble(got[0]), glm::dvec3(0));
      const std::vector<glm::dvec3> wp = test::WorldPositions(humanik.skeleton, test::ToDouble(want), glm::dvec3(0));
      for (size_t j = 0; j < want.size(); ++j) {
        worst_local = std::max(worst_local, AngleBetween(got[0][j], want[j]));
        const int parent = humanik.skeleton[j].parent;
        if (parent != kNoParent && map->source_of_target[j] >= 0 && map->source_of_target[parent] >= 0) {
          worst_direction = std::max(worst_direction, Angle(gp[j] - gp[parent], wp[j] - wp[parent]));
        }
      }
      ++compared;
    }
    EXPECT_GT(compared, 200u);
    EXPECT_LT(worst_local, 1e-4) << "radians, local rotations, alignment " << align;
    EXPECT_LT(worst_direction, 1e-4) << "radians, bone directions, alignment " << align;
    RecordProperty(std::string("worst_local_radians_align_") + (align ? "on" : "off"), Sci(worst_local));
    RecordProperty(std::string("worst_direction_radians_align_") + (align ? "on" : "off"), Sci(worst_direction));
  }
}

// Malformed OSC of every kind, and VMC messages that are not right, each counted under its reason while
// a live VMC stream keeps reaching its subscriber.
TEST(Vmc, MalformedInputIsCountedWhileTheStreamKeepsFlowing) {
  Harness h(server::DefaultServerConfig());
  vmc::Decoder vmc_in({"performer", nullptr});
  native::Decoder control(native::Port::kSubscribers, &DefaultOutputFormat());
  const auto frame = [](float y) { return Bundle({BonePos("Hips", Vec3(0, y, 0)), BonePos("Spine", Vec3(0, 0.1f, 0)), kApply}); };
  h.Run(vmc_in, {frame(1.0f)});
  h.Run(control, {Subscription("performer", "humanik")}, 50001);
  h.TakeSent();

  const std::vector<uint8_t> good = frame(1.0f);
  const auto with = [&](size_t at, std::initializer_list<uint8_t> bytes) {
    std::vector<uint8_t> d = good;
    std::copy(bytes.begin(), bytes.end(), d.begin() + static_cast<std::ptrdiff_t>(at));
    return d;
  };
  const auto message = [](const std::string& address, const std::string& tags, auto&& add) {
    std::vector<uint8_t> buffer(512);
    osc::Writer w(buffer);
    w.BeginMessage(address, tags);
    add(w);
    w.EndMessage();
    return std::vector<uint8_t>(w.bytes().begin(), w.bytes().end());
  };
  // Bytes 16..19 are the first element's size; the message then starts with "/VMC/Ext/Bone/Pos\0\0\0"
  // and ",sfffffff\0\0\0".
  const size_t first = 20, tags = first + 20;
  struct Case {
    std::string what;
    std::vector<uint8_t> bytes;
    DropReason reason;
  };
  std::vector<uint8_t> deep;
  for (int i = 0; i < 9; ++i) {  // nine bundles, each holding the next: one past the depth limit
    std::vector<uint8_t> outer = {'#', 'b', 'u', 'n', 'd', 'l', 'e', 0, 0, 0, 0, 0, 0, 0, 0, 1};
    if (!deep.empty()) {
      const uint32_t size = static_cast<uint32_t>(deep.size());
      outer.insert(outer.end(), {static_cast<uint8_t>(size >> 24), static_cast<uint8_t>(size >> 16), static_cast<uint8_t>(size >> 8),
                                 static_cast<uint8_t>(size)});
      outer.insert(outer.end(), deep.begin(), deep.end());
    }
    deep = std::move(outer);
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Case> cases = {
      {"truncated string", [&] {
         std::vector<uint8_t> d = message("/VMC/Ext/Bone/Pos", "s", [](osc::Writer& w) { w.AddString("LeftUpperArm"); });
         d.resize(d.size() - 8);  // inside the bone's name
         return d;
       }(), DropReason::kOscTruncated},
      {"bundle element size that lies", with(16, {0, 0, 0x40, 0}), DropReason::kOscElementSize},
      {"element size not a multiple of 4", with(16, {0, 0, 0, 0x53}), DropReason::kOscElementSize},
      {"non-zero padding", with(first + 18, {'x'}), DropReason::kOscPadding},
      {"type tags without ','", with(tags, {'x'}), DropReason::kOscTypeTags},
      {"unknown type tag", with(tags + 1, {'Q'}), DropReason::kOscTypeTags},
      {"bundles nested too deep", deep, DropReason::kOscTooDeep},
      {"not OSC", {'A', 'M', 'S', 'F', 1, 2, 3, 4}, DropReason::kOscNotOsc},
      {"bytes after the last argument", [&] {
         std::vector<uint8_t> d = message("/VMC/Ext/T", "f", [](osc::Writer& w) { w.AddFloat(1); });
         d.insert(d.end(), {0, 0, 0, 0});
         return d;
       }(), DropReason::kOscTrailing},
      {"NaN in a bone", Bundle({BonePos("Spine", Vec3(nan, 0, 0))}), DropReason::kNonFinite},
      {"rotation far from unit", Bundle({{"/VMC/Ext/Bone/Pos", "Spine", {0, 0, 0, 0, 0, 0, 2}}}), DropReason::kNotNormalized},
      {"too few arguments", Bundle({{"/VMC/Ext/Bone/Pos", "Spine", {0, 0, 0}}}), DropReason::kVmcArguments},
      {"wrong argument types", message("/VMC/Ext/Bone/Pos", "ifffffff",
                                       [](osc::Writer& w) {
                                         w.AddInt(1);
                                         for (int i = 0; i < 7; ++i) w.AddFloat(0);
                                       }),
       DropReason::kVmcArguments},
      {"extra arguments", Bundle({{"/VMC/Ext/Bone/Pos", "Spine", {0, 0.1f, 0, 0, 0, 0, 1, 5}}}), DropReason::kVmcExtraArguments},
      {"unknown address", Bundle({{"/avatar/parameters/x", "", {1}}}), DropReason::kVmcAddress},
      {"unknown bone", Bundle({BonePos("Tail", Vec3(0))}), DropReason::kVmcBone},
  };
  ASSERT_GE(cases.size(), 10u);
  float y = 1.0f;
  for (const Case& c : cases) {
    const DropCounts before = h.engine.stats().drops;
    y += 0.01f;
    h.Run(vmc_in, {c.bytes, frame(y)}, 40000);
    EXPECT_EQ(h.dropped(c.reason), before[static_cast<size_t>(c.reason)] + 1) << c.what;
    EXPECT_EQ(TargetFrames(h.TakeSent()).size(), 1u) << "the live frame after " << c.what;
  }
}

// The sequences of the TargetFrames among `sent`, in order.
std::vector<uint64_t> SequencesSent(const std::vector<std::vector<uint8_t>>& sent) {
  std::vector<uint64_t> sequences;
  for (const auto& d : sent) {
    if (native::Inspect(d).kind == native::MessageKind::kTargetFrame) sequences.push_back(fb::GetTargetFrame(d.data())->sequence());
  }
  return sequences;
}

// A frame that lacks a bone is complete only when the next frame begins, in the next frame's datagram
// and so in its receive batch: it still goes out, one frame late, instead of being superseded.
TEST(Vmc, AFrameLackingABoneGoesOutOneFrameLateNotSuperseded) {
  Harness h(server::DefaultServerConfig());
  vmc::Decoder vmc_in({"performer", nullptr});
  native::Decoder control(native::Port::kSubscribers, &DefaultOutputFormat());
  const auto whole = [](float y) { return Bundle({BonePos("Hips", Vec3(0, y, 0)), BonePos("Spine", Vec3(0, 0.1f, 0)), kApply}); };
  const auto lacking = [](float y) { return Bundle({BonePos("Hips", Vec3(0, y, 0)), kApply}); };
  h.Run(vmc_in, {whole(1.0f)});
  h.Run(control, {Subscription("performer", "humanik")}, 50001);
  h.TakeSent();
  h.Run(vmc_in, {whole(1.1f)});
  EXPECT_EQ(SequencesSent(h.TakeSent()), (std::vector<uint64_t>{2}));
  h.Run(vmc_in, {lacking(1.2f)});
  EXPECT_TRUE(SequencesSent(h.TakeSent()).empty()) << "it waits for the next frame to begin";
  h.Run(vmc_in, {whole(1.3f)});
  EXPECT_EQ(SequencesSent(h.TakeSent()), (std::vector<uint64_t>{3, 4})) << "the late frame, then the next";
  // Both in one receive batch, too.
  h.Run(vmc_in, {lacking(1.4f), whole(1.5f)});
  EXPECT_EQ(SequencesSent(h.TakeSent()), (std::vector<uint64_t>{5, 6}));
  EXPECT_EQ(h.dropped(DropReason::kSupersededInBatch), 0u);
  // Two whole frames in one batch are still one frame out: the newest.
  h.Run(vmc_in, {whole(1.6f), whole(1.7f)});
  EXPECT_EQ(SequencesSent(h.TakeSent()), (std::vector<uint64_t>{8}));
  EXPECT_EQ(h.dropped(DropReason::kSupersededInBatch), 1u);
}

// A subscriber waiting for a VMC stream: the stream's first frame announces it and starts the
// retarget's build, so no output can send that frame. It is counted (`building`), so every frame in is
// sent or counted under a reason.
TEST(Vmc, AStreamsFirstFrameWhileItsRetargetBuildsIsCounted) {
  Harness h(server::DefaultServerConfig());
  vmc::Decoder vmc_in({"performer", nullptr});
  native::Decoder control(native::Port::kSubscribers, &DefaultOutputFormat());
  h.Run(control, {Subscription("performer", "humanik")}, 50001);
  h.TakeSent();
  const auto whole = [](float y) { return Bundle({BonePos("Hips", Vec3(0, y, 0)), BonePos("Spine", Vec3(0, 0.1f, 0)), kApply}); };
  h.Run(vmc_in, {whole(1.0f)});
  EXPECT_TRUE(SequencesSent(h.TakeSent()).empty());
  EXPECT_EQ(h.dropped(DropReason::kRetargetBuilding), 1u);
  h.Run(vmc_in, {whole(1.1f)});
  EXPECT_EQ(SequencesSent(h.TakeSent()), (std::vector<uint64_t>{2}));
  EXPECT_EQ(h.engine.stats().frames_in, 2u);
  EXPECT_EQ(h.dropped(DropReason::kRetargetBuilding), 1u) << "built: the next frame went out";
}

}  // namespace
}  // namespace animera
