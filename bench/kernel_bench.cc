// SPDX-License-Identifier: MIT
//
// Google Benchmark program for the retarget kernel and its competitors (see kernel_competitors.h).
// Items processed are joints, so the rates compare directly across joint counts.
#include <benchmark/benchmark.h>

#include <map>

#include "kernel_competitors.h"

namespace animera::bench {
namespace {

const KernelBenchRig& RigFor(size_t joints) {
  static std::map<size_t, KernelBenchRig> rigs;
  auto it = rigs.find(joints);
  if (it == rigs.end()) it = rigs.emplace(joints, MakeKernelBenchRig(joints, BestIsa())).first;
  return it->second;
}

void Naive(benchmark::State& state) {
  const KernelBenchRig& rig = RigFor(static_cast<size_t>(state.range(0)));
  std::vector<Quat> target(rig.pose.size());
  NaiveScratch scratch;
  for (auto _ : state) {
    RetargetNaive(rig, rig.pose, target, scratch);
    benchmark::DoNotOptimize(target.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

void Glm(benchmark::State& state) {
  const KernelBenchRig& rig = RigFor(static_cast<size_t>(state.range(0)));
  std::vector<Quat> target(rig.pose.size());
  for (auto _ : state) {
    RetargetGlm(rig, rig.pose, target);
    benchmark::DoNotOptimize(target.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

void Kernel(benchmark::State& state) {
  const KernelBenchRig& rig = RigFor(static_cast<size_t>(state.range(0)));
  std::vector<Quat> target(rig.pose.size());
  state.SetLabel(std::string(IsaName(rig.rig.table.isa)));
  for (auto _ : state) {
    RetargetKernel(rig, rig.pose, target);
    benchmark::DoNotOptimize(target.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

// Cold cache: cycles through enough distinct rigs and poses (about 8 MB) that each run starts from
// memory beyond the L2, as a server serving many subscribers would.
void KernelCold(benchmark::State& state) {
  const size_t joints = static_cast<size_t>(state.range(0));
  const size_t copies = std::max<size_t>(8, (8u << 20) / (joints * 56 + 1));
  std::vector<KernelBenchRig> rigs;
  for (size_t i = 0; i < copies; ++i) rigs.push_back(MakeKernelBenchRig(joints, BestIsa(), static_cast<uint32_t>(i + 1)));
  std::vector<Quat> target(joints);
  size_t next = 0;
  for (auto _ : state) {
    const KernelBenchRig& rig = rigs[next];
    next = next + 1 == copies ? 0 : next + 1;
    RetargetKernel(rig, rig.pose, target);
    benchmark::DoNotOptimize(target.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

void Memcpy(benchmark::State& state) {
  const KernelBenchRig& rig = RigFor(static_cast<size_t>(state.range(0)));
  std::vector<Quat> target(rig.pose.size());
  for (auto _ : state) {
    CopyMemcpy(rig.pose, target);
    benchmark::DoNotOptimize(target.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

BENCHMARK(Naive)->Arg(16)->Arg(150)->Arg(1024);
BENCHMARK(Glm)->Arg(16)->Arg(150)->Arg(1024);
BENCHMARK(Kernel)->Arg(16)->Arg(150)->Arg(1024);
BENCHMARK(KernelCold)->Arg(150);
BENCHMARK(Memcpy)->Arg(16)->Arg(150)->Arg(1024);

}  // namespace
}  // namespace animera::bench

BENCHMARK_MAIN();
