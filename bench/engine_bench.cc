// SPDX-License-Identifier: MIT
//
// Google Benchmark program for the server's frame path without sockets: what the "server" stage of
// `animera bench latency` spends between recvmmsg returning and sendmmsg being called, whole and in its
// parts (verification, rotation checks, the retarget, the TargetFrame fields). A 150-joint source with
// random joint axes, one subscriber with its own random target skeleton, as in the latency benchmark.
#include <benchmark/benchmark.h>

#include <memory>
#include <optional>
#include <vector>

#include "contacts/contacts_pass.h"
#include "kernel/retarget_job.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "engine/engine.h"
#include "io/formats.h"
#include "protocols/native/decoder.h"
#include "server/config.h"
#include "synthetic_rig.h"
#include "protocols/native/messages.h"
#include "protocols/registry/output_formats.h"
#include "protocols/shared_key/replay_guard.h"
#include "protocols/shared_key/shared_key.h"

namespace animera::bench {
namespace {

std::vector<uint8_t> Bytes(const flatbuffers::FlatBufferBuilder& b) {
  return {b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()};
}

// A running engine with ready subscribers (one by default; `identical` ones share one output, the others
// each have their own target skeleton), and a queue of source frames to feed it.
struct EngineRig final : engine::Transmitter {
  explicit EngineRig(size_t joints, size_t subscribers = 1, bool identical = true, timing::Delivery delivery = {},
                     server::ServerConfig config = server::DefaultServerConfig())
      : pair(MakeSyntheticPair(joints, 150, false)) {
    engine = std::make_unique<engine::Engine>(
        std::move(config), [this](std::unique_ptr<engine::RetargetBuild> b) { builds.push_back(std::move(b)); }, 1);
    out = std::make_unique<engine::Outbox>(*this, engine::OutboxCapacity(engine->config()));
    flatbuffers::FlatBufferBuilder b;
    native::BuildSkeletonAnnouncement(b, "bench", 1, pair.source);
    std::vector<uint8_t> announcement = Bytes(b);
    Feed(announcement, true);
    for (size_t i = 0; i < subscribers; ++i) {
      SubscriptionRequest request;
      request.stream = "bench";
      request.target = i == 0 || identical ? pair.target : MakeSyntheticTarget(pair.parents, static_cast<uint32_t>(1000 + i));
      request.delivery = delivery;
      native::BuildSubscription(b, request);
      std::vector<uint8_t> subscription = Bytes(b);
      from = net::Endpoint::LoopbackV4(static_cast<uint16_t>(2000 + i));
      Feed(subscription, false);
      // Answered with a Challenge: the same request again with its token, as a client sends it.
      request.token = std::exchange(token, {});
      native::BuildSubscription(b, request);
      subscription = Bytes(b);
      Feed(subscription, false);
    }
    from = net::Endpoint::LoopbackV4(1000);
    setting_up = false;
    for (auto& build : builds) {
      build->Run();
      engine->CompleteBuild(std::move(build), *out);
    }
    builds.clear();
    std::vector<Quat> pose(joints);
    for (size_t j = 0; j < joints; ++j) {
      const float a = 0.01f * static_cast<float>(j);
      pose[j] = Quat{std::sin(a), 0.0f, 0.0f, std::cos(a)};
    }
    for (uint64_t i = 1; i <= kFrames; ++i) {
      native::BuildSourceFrame(b, {"bench", i, 1, i, i, Vec3(0, 1, 0)}, pose);
      frames.push_back(Bytes(b));
    }
  }

  void Feed(std::span<uint8_t> d, bool ingress) {
    Datagram in{d, from, now, false, 0};
    engine->OnDatagrams(std::span<Datagram>(&in, 1), ingress ? ingress_decoder : subscriber_decoder, now, *out);
  }
  // The shell's send, without the sockets.
  uint64_t Now() override { return 3; }
  void Transmit(std::span<const engine::Outbound> datagrams, std::span<char> taken) override {
    for (size_t i = 0; i < datagrams.size(); ++i) {
      const engine::Outbound& o = datagrams[i];
      if (setting_up && native::Inspect(o.bytes).kind == native::MessageKind::kChallenge) {
        const std::span<const uint8_t> t = native::ChallengeToken(*fb::GetChallenge(o.bytes.data()));
        token.assign(t.begin(), t.end());
      }
      if (key) benchmark::DoNotOptimize(key->TagOf(o.bytes));  // with a shared key: one tag per datagram
      taken[i] = 1;
    }
  }

  static constexpr uint64_t kFrames = 1 << 14;
  SyntheticPair pair;
  native::Decoder ingress_decoder{native::Port::kIngress};
  native::Decoder subscriber_decoder{native::Port::kSubscribers, &DefaultOutputFormat()};
  std::unique_ptr<engine::Engine> engine;
  std::unique_ptr<engine::Outbox> out;
  std::vector<std::unique_ptr<engine::RetargetBuild>> builds;
  std::vector<std::vector<uint8_t>> frames;
  net::Endpoint from = net::Endpoint::LoopbackV4(1000);
  std::vector<uint8_t> token;  // of the last Challenge
  std::optional<SharedKey> key;  // set: frames arrive tagged and are verified, and what leaves is tagged
  bool setting_up = true;      // afterwards Transmit looks for no Challenge
  uint64_t now = 2;            // the receive time of what Feed gives the engine
};

// The whole frame path: one datagram in, verified, sequenced, retargeted into the subscriber's
// prebuilt TargetFrame, stamped and finished. Frames are fed in sequence order; when the queue runs
// out the session changes, which the sequence tracker takes as a sender restart.
void FeedFrames(benchmark::State& state, EngineRig& rig) {
  size_t next = 0;
  uint64_t session = 1;
  ReplayGuard guard(0, uint64_t{3600} * 1'000'000'000);  // the tags are made before the timing, in batches
  // With a key, each frame carries its tag after its bytes, as it arrives from a keyed source.
  const auto tag_all = [&] {
    for (auto& f : rig.frames) {
      f.resize(f.size() - SharedKey::kTagSize);
      const SharedKey::Tag tag = rig.key->TagOf(f);
      f.insert(f.end(), tag.begin(), tag.end());
    }
  };
  if (rig.key) {
    for (auto& f : rig.frames) f.resize(f.size() + SharedKey::kTagSize);
    tag_all();
  }
  for (auto _ : state) {
    if (next == rig.frames.size()) {
      state.PauseTiming();
      ++session;
      for (auto& f : rig.frames) fb::GetMutableSourceFrame(f.data())->mutate_session(session);
      if (rig.key) tag_all();
      next = 0;
      state.ResumeTiming();
    }
    std::span<uint8_t> datagram(rig.frames[next++]);
    if (rig.key) {
      const std::optional<std::span<uint8_t>> body = rig.key->Verify(datagram);
      // And taken once, as the shell's replay guard takes it (one wall-clock read per receive batch).
      const std::span<const uint8_t, SharedKey::kNonceSize> nonce(datagram.data() + datagram.size() - SharedKey::kTagSize,
                                                                  SharedKey::kNonceSize);
      if (!body || guard.Admit(nonce, SharedKey::WallClockNs()) != ReplayGuard::Verdict::kFresh) {
        state.SkipWithError("a tag did not verify, or was not fresh");
        return;
      }
      datagram = *body;
    }
    rig.Feed(datagram, true);
  }
}

void FramePath(benchmark::State& state) {
  EngineRig rig(static_cast<size_t>(state.range(0)));
  if (state.range(1) != 0) rig.key = SharedKey::Generate();
  FeedFrames(state, rig);
  if (rig.out->counts().frames_out == 0) state.SkipWithError("no frames went out");
  state.counters["frames_out"] = static_cast<double>(rig.out->counts().frames_out);
  state.counters["in_bytes"] = static_cast<double>(rig.frames[0].size());
}

// The same with `timecode 29.97 drop`: each frame labelled with its arrival's timecode (the source sends
// none), the label written into the TargetFrame.
void FramePathWithTimecode(benchmark::State& state) {
  server::ServerConfig config = server::DefaultServerConfig();
  config.timecode = timing::ParseTimecodeRate("29.97", true).value();
  EngineRig rig(static_cast<size_t>(state.range(0)), 1, true, {}, std::move(config));
  FeedFrames(state, rig);
  if (rig.out->counts().frames_out == 0) state.SkipWithError("no frames went out");
  state.counters["frames_out"] = static_cast<double>(rig.out->counts().frames_out);
}

// A forged Subscribe with an inline skeleton of N joints, as a flood brings them: what the engine spends
// on one before it answers with a Challenge (address validation, protocol/README.md).
void ForgedSubscribe(benchmark::State& state) {
  EngineRig rig(150);
  SubscriptionRequest request;
  request.stream = "bench";
  request.target = MakeSyntheticTarget(rig.pair.parents, 5);
  if (state.range(0) != 150) request.target = MakeSyntheticPair(static_cast<size_t>(state.range(0)), 9, false).target;
  flatbuffers::FlatBufferBuilder b;
  native::BuildSubscription(b, request);
  std::vector<uint8_t> subscribe = Bytes(b);
  uint16_t port = 0;
  const uint64_t unproven = rig.engine->stats().drops[static_cast<size_t>(DropReason::kUnproven)];
  for (auto _ : state) {
    rig.from = net::Endpoint::Parse("127.2." + std::to_string(port >> 8) + "." + std::to_string(port & 0xff) + ":9").value();
    ++port;
    rig.Feed(subscribe, false);
  }
  if (rig.engine->subscriber_count() != 1) state.SkipWithError("a forged Subscribe was served");
  state.counters["unproven"] = static_cast<double>(rig.engine->stats().drops[static_cast<size_t>(DropReason::kUnproven)] - unproven);
  state.counters["bytes"] = static_cast<double>(subscribe.size());
}

// Its parts, each on the same datagram.
void Verify(benchmark::State& state) {
  EngineRig rig(static_cast<size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(native::Inspect(rig.frames[0]));
}

void CheckRotations(benchmark::State& state) {
  EngineRig rig(static_cast<size_t>(state.range(0)));
  auto* frame = fb::GetMutableSourceFrame(rig.frames[0].data());
  const std::span<Quat> rotations(const_cast<Quat*>(native::Rotations(*frame).data()), frame->rotations()->size());
  for (auto _ : state) {
    benchmark::DoNotOptimize(animera::CheckRotations(rotations));
    benchmark::ClobberMemory();
  }
}

void Retarget(benchmark::State& state) {
  EngineRig rig(static_cast<size_t>(state.range(0)));
  Result<animera::Retarget> built = BuildRetarget(rig.pair.source, rig.pair.target, AutoJointMap(rig.pair.source, rig.pair.target), RetargetOptions{});
  if (!built) {
    state.SkipWithError(built.message().c_str());
    return;
  }
  const auto* frame = fb::GetSourceFrame(rig.frames[0].data());
  const std::span<const Quat> source = native::Rotations(*frame);
  AlignedVector<Quat> target(built->table.target_joint_count);
  Vec3 root(0.0f);
  for (auto _ : state) {
    RetargetJob{&built->table, source, Vec3(0, 1, 0), target, &root}.Run();
    benchmark::DoNotOptimize(target.data());
    benchmark::ClobberMemory();
  }
}

// The contacts pass per frame against the kernel alone, side by side: CMU 01_01 onto humanik (22 joints),
// the capture's frames in order at its 120 Hz, so feet plant, blend and let go as they do live. Both
// run the same retarget (the root scaled by the legs' ratio); contacts=1 adds the pass after the kernel.
void ContactsPass(benchmark::State& state) {
  Result<CharacterFile> capture = LoadCharacter("/usr/share/assimp/models/BVH/01_01.bvh");
  Result<CharacterFile> humanik = LoadCharacter("humanik", SkeletonOnly());
  if (!capture || !humanik) {
    state.SkipWithError(!capture ? capture.message().c_str() : humanik.message().c_str());
    return;
  }
  RetargetOptions on;
  on.contacts = true;
  const Skeleton& source = capture->skeleton;
  Result<contacts::ContactRetarget> built =
      contacts::BuildContactRetarget(source, humanik->skeleton, AutoJointMap(source, humanik->skeleton), on);
  if (!built) {
    state.SkipWithError(built.message().c_str());
    return;
  }
  const bool with_contacts = state.range(0) != 0;
  const Motion& motion = *capture->motion;
  const RetargetTable& table = built->retarget.table;
  AlignedVector<Quat> target(table.target_joint_count);
  Vec3 root(0.0f);
  const int64_t period = std::llround(motion.frame_time * 1e9);
  size_t f = 0;
  int64_t time = 0;
  for (auto _ : state) {
    RetargetJob{&table, motion.Frame(f), motion.root_positions[f], target, &root}.Run();
    if (with_contacts) root = built->contacts->Run(motion.Frame(f), motion.root_positions[f], time, target, root);
    benchmark::DoNotOptimize(target.data());
    benchmark::ClobberMemory();
    f = f + 1 == motion.frame_count() ? 0 : f + 1;
    time += period;
  }
  state.counters["joints"] = static_cast<double>(table.target_joint_count);
}

// Fan-out: one source frame to `subscribers` addresses, identical subscribers sharing one output (one
// kernel run, one datagram) or each with its own retarget.
void FanOut(benchmark::State& state) {
  EngineRig rig(150, static_cast<size_t>(state.range(0)), state.range(1) != 0);
  FeedFrames(state, rig);
  state.counters["kernel_runs_per_frame"] =
      static_cast<double>(rig.engine->stats().kernel_runs) / static_cast<double>(rig.engine->stats().frames_in);
}

// Clock deliveries (docs/server.md, max_clock_joint_rate): 12 outputs of N joints, each on its own
// 1000 Hz clock, fed a 120 fps stream; one iteration is one millisecond's OnClock, 12 frames each the
// interpolation of two retargeted frames, encoded and listed for sending (sockets excluded). The frames
// of the stream are fed outside the timing. The clock budget's worth of such frames per second is
// max_clock_joint_rate / max(N, 32) of them.
void ClockTicks(benchmark::State& state) {
  server::ServerConfig config = server::DefaultServerConfig();
  // The cost is asked for here, not the limits: one host asks for all twelve.
  config.max_clock_joint_rate = config.max_clock_joint_rate_per_host = 100'000'000;
  config.max_builds_per_host = 64;
  const size_t outputs = 12;
  EngineRig rig(static_cast<size_t>(state.range(0)), outputs, false, timing::ClockDelivery(1000, 1), std::move(config));
  const uint64_t frame_period = 8'333'333, tick = 1'000'000;
  uint64_t next_frame = 0, sequence = 0, now = 1'000'000'000;
  flatbuffers::FlatBufferBuilder b;
  std::vector<Quat> pose(rig.pair.source.size(), kIdentityQuat);
  std::vector<uint8_t> frame;
  const uint64_t frames_before = rig.out->counts().frames_out;
  for (auto _ : state) {
    now += tick;
    if (now >= next_frame) {
      state.PauseTiming();
      ++sequence;
      for (size_t j = 0; j < pose.size(); ++j) {
        const float a = 0.001f * static_cast<float>(sequence * (j + 1) % 1000);
        pose[j] = Quat{std::sin(a), 0.0f, 0.0f, std::cos(a)};
      }
      native::BuildSourceFrame(b, {"bench", sequence, 1, now, now, Vec3(0, 1, 0)}, pose);
      frame = Bytes(b);
      rig.now = now;
      rig.Feed(frame, true);
      next_frame = now + frame_period;
      state.ResumeTiming();
    }
    rig.engine->OnClock(now, *rig.out);
  }
  const double sent = static_cast<double>(rig.out->counts().frames_out - frames_before);
  if (sent < static_cast<double>(state.iterations() * (outputs - 1))) state.SkipWithError("the clocks did not all send");
  state.counters["frames_per_iteration"] = sent / static_cast<double>(state.iterations());
}

// VMC out: one 55-bone frame of the built-in unity character encoded (Unity-space floats written into
// the prebuilt bundles), and the same with the retarget before it.
struct VmcRig {
  VmcRig() {
    source = LoadCharacter("cmu", SkeletonOnly()).value().skeleton;
    target = LoadCharacter("unity", SkeletonOnly()).value().skeleton;
    retarget = BuildRetarget(source, target, AutoJointMap(source, target)).value();
    encoder = std::move(FindOutputFormat("vmc").value()->make(EncoderSetup{"bench", &target, &retarget->table, 1, 1, 0}).value());
    pose.assign(source.size(), kIdentityQuat);
    for (size_t j = 0; j < pose.size(); ++j) pose[j] = Quat{std::sin(0.01f * static_cast<float>(j)), 0, 0, std::cos(0.01f * static_cast<float>(j))};
  }
  Skeleton source, target;
  std::optional<animera::Retarget> retarget;
  std::unique_ptr<EgressEncoder> encoder;
  std::vector<Quat> pose;
};

void VmcEncode(benchmark::State& state) {
  VmcRig rig;
  const std::span<Quat> rotations = rig.encoder->Rotations(0);
  RetargetJob{&rig.retarget->table, rig.pose, Vec3(0, 17, 0), rotations, nullptr}.Run();
  uint64_t sequence = 0;
  for (auto _ : state) {
    rig.encoder->Encode(0, FrameStamps{++sequence, 1, 0, 0, sequence}, Vec3(0, 0.95f, 0));
    benchmark::ClobberMemory();
  }
  state.counters["bones"] = static_cast<double>(rotations.size());
  state.counters["datagrams"] = static_cast<double>(rig.encoder->Datagrams(0).size());
}

void VmcRetargetAndEncode(benchmark::State& state) {
  VmcRig rig;
  const std::span<Quat> rotations = rig.encoder->Rotations(0);
  uint64_t sequence = 0;
  Vec3 root(0.0f);
  for (auto _ : state) {
    RetargetJob{&rig.retarget->table, rig.pose, Vec3(0, 17, 0), rotations, &root}.Run();
    rig.encoder->Encode(0, FrameStamps{++sequence, 1, 0, 0, sequence}, root);
    benchmark::ClobberMemory();
  }
}

// keyed: the same with a shared key (protocols/shared_key/shared_key.h): the frame's tag verified and its
// nonce taken by the replay guard on the way in, the TargetFrame's computed on the way out.
BENCHMARK(FramePath)->ArgNames({"joints", "keyed"})->Args({150, 0})->Args({150, 1});
BENCHMARK(FramePathWithTimecode)->ArgName("joints")->Arg(150);
BENCHMARK(ForgedSubscribe)->Arg(1024);
BENCHMARK(FanOut)->ArgNames({"subscribers", "identical"})->Args({16, 1})->Args({16, 0});
BENCHMARK(ClockTicks)->Arg(32)->Arg(150);
BENCHMARK(VmcEncode);
BENCHMARK(VmcRetargetAndEncode);
BENCHMARK(Verify)->Arg(150);
BENCHMARK(CheckRotations)->Arg(150);
BENCHMARK(Retarget)->Arg(150);
BENCHMARK(ContactsPass)->ArgNames({"contacts"})->Arg(0)->Arg(1);

}  // namespace
}  // namespace animera::bench

BENCHMARK_MAIN();
