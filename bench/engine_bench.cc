// SPDX-License-Identifier: MIT
//
// Google Benchmark program for the server's frame path without sockets: what the "server" stage of
// `animera bench latency` spends between recvmmsg returning and sendmmsg being called, whole and in its
// parts (verification, rotation checks, the retarget, the TargetFrame fields). A 150-joint source with
// random joint axes, one subscriber with its own random target skeleton, as in the latency benchmark.
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "kernel/retarget_job.h"
#include "rig/joint_map.h"
#include "rig/rig_builder.h"
#include "server/engine.h"
#include "synthetic_rig.h"
#include "wire/messages.h"

namespace animera::bench {
namespace {

std::vector<uint8_t> Bytes(const flatbuffers::FlatBufferBuilder& b) {
  return {b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize()};
}

// A running engine with one ready subscriber, and a queue of source frames to feed it.
struct EngineRig {
  explicit EngineRig(size_t joints) : pair(MakeSyntheticPair(joints, 150, false)) {
    engine = std::make_unique<server::Engine>(
        server::DefaultServerConfig(), [this](std::unique_ptr<server::RigBuild> b) { builds.push_back(std::move(b)); }, 1);
    flatbuffers::FlatBufferBuilder b;
    wire::BuildSkeletonAnnouncement(b, "bench", 1, pair.source);
    std::vector<uint8_t> announcement = Bytes(b);
    Feed(announcement, true);
    wire::SubscriptionRequest request;
    request.stream = "bench";
    request.target = pair.target;
    wire::BuildSubscription(b, request);
    std::vector<uint8_t> subscription = Bytes(b);
    Feed(subscription, false);
    for (auto& build : builds) {
      build->Run();
      engine->CompleteBuild(std::move(build));
      Finish();
    }
    builds.clear();
    std::vector<Quat> pose(joints);
    for (size_t j = 0; j < joints; ++j) {
      const float a = 0.01f * static_cast<float>(j);
      pose[j] = Quat{std::sin(a), 0.0f, 0.0f, std::cos(a)};
    }
    for (uint64_t i = 1; i <= kFrames; ++i) {
      wire::BuildSourceFrame(b, {"bench", i, 1, i, i, Vec3(0, 1, 0)}, pose);
      frames.push_back(Bytes(b));
    }
  }

  void Feed(std::vector<uint8_t>& d, bool ingress) {
    server::Inbound in{std::span<uint8_t>(d), from, 2, false, 0};
    ingress ? engine->OnIngress(std::span<server::Inbound>(&in, 1))
            : engine->OnSubscriber(std::span<server::Inbound>(&in, 1), 2);
    Finish();
  }
  void Finish() {
    engine->StampSendTime(3);
    engine->FinishSend(std::span<const char>(sent).first(engine->outgoing().size()));
  }

  static constexpr uint64_t kFrames = 1 << 14;
  SyntheticPair pair;
  std::unique_ptr<server::Engine> engine;
  std::vector<std::unique_ptr<server::RigBuild>> builds;
  std::vector<std::vector<uint8_t>> frames;
  std::vector<char> sent = std::vector<char>(64, 1);
  net::Endpoint from = net::Endpoint::LoopbackV4(1000);
};

// The whole frame path: one datagram in, verified, sequenced, retargeted into the subscriber's
// prebuilt TargetFrame, stamped and finished. Frames are fed in sequence order; when the queue runs
// out the session changes, which the sequence tracker takes as a sender restart.
void FramePath(benchmark::State& state) {
  EngineRig rig(static_cast<size_t>(state.range(0)));
  size_t next = 0;
  uint64_t session = 1;
  for (auto _ : state) {
    if (next == rig.frames.size()) {
      state.PauseTiming();
      ++session;
      for (auto& f : rig.frames) {
        fb::GetMutableSourceFrame(f.data())->mutate_session(session);
      }
      next = 0;
      state.ResumeTiming();
    }
    rig.Feed(rig.frames[next++], true);
  }
  if (rig.engine->stats().frames_out == 0) state.SkipWithError("no frames went out");
  state.counters["frames_out"] = static_cast<double>(rig.engine->stats().frames_out);
}

// Its parts, each on the same datagram.
void Verify(benchmark::State& state) {
  EngineRig rig(static_cast<size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(wire::Inspect(rig.frames[0]));
}

void CheckRotations(benchmark::State& state) {
  EngineRig rig(static_cast<size_t>(state.range(0)));
  auto* frame = fb::GetMutableSourceFrame(rig.frames[0].data());
  const std::span<Quat> rotations(const_cast<Quat*>(wire::Rotations(*frame).data()), frame->rotations()->size());
  for (auto _ : state) {
    benchmark::DoNotOptimize(wire::CheckRotations(rotations));
    benchmark::ClobberMemory();
  }
}

void Retarget(benchmark::State& state) {
  EngineRig rig(static_cast<size_t>(state.range(0)));
  Result<Rig> built = BuildRig(rig.pair.source, rig.pair.target, AutoJointMap(rig.pair.source, rig.pair.target), RigOptions{});
  if (!built) {
    state.SkipWithError(built.message().c_str());
    return;
  }
  const auto* frame = fb::GetSourceFrame(rig.frames[0].data());
  const std::span<const Quat> source = wire::Rotations(*frame);
  AlignedVector<Quat> target(built->table.target_joint_count);
  Vec3 root(0.0f);
  for (auto _ : state) {
    RetargetJob{&built->table, source, Vec3(0, 1, 0), target, &root}.Run();
    benchmark::DoNotOptimize(target.data());
    benchmark::ClobberMemory();
  }
}

BENCHMARK(FramePath)->Arg(150);
BENCHMARK(Verify)->Arg(150);
BENCHMARK(CheckRotations)->Arg(150);
BENCHMARK(Retarget)->Arg(150);

}  // namespace
}  // namespace animera::bench

BENCHMARK_MAIN();
