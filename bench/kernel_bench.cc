// SPDX-License-Identifier: MIT
//
// Google Benchmark program for the retarget kernel and its competitors (see kernel_competitors.h).
// Items processed are joints, so the rates compare directly across joint counts. The GLM loop and the
// kernel run once per ISA this CPU supports (Glm/avx2/150 against Kernel/avx2/150), each compiled for
// that ISA, so each pair compares code built for the same instructions.
#include <benchmark/benchmark.h>

#include <map>
#include <string>
#include <utility>

#include "kernel_competitors.h"

namespace animera::bench {
namespace {

const KernelBenchRig& RigFor(size_t joints, Isa isa) {
  static std::map<std::pair<size_t, Isa>, KernelBenchRig> rigs;
  auto it = rigs.find({joints, isa});
  if (it == rigs.end()) it = rigs.emplace(std::pair{joints, isa}, MakeKernelBenchRig(joints, isa)).first;
  return it->second;
}

void Naive(benchmark::State& state) {
  const KernelBenchRig& rig = RigFor(static_cast<size_t>(state.range(0)), BestIsa());
  std::vector<Quat> target(rig.pose.size());
  NaiveScratch scratch;
  for (auto _ : state) {
    RetargetNaive(rig, rig.pose, target, scratch);
    benchmark::DoNotOptimize(target.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

void Glm(benchmark::State& state, Isa isa) {
  const KernelBenchRig& rig = RigFor(static_cast<size_t>(state.range(0)), isa);
  std::vector<Quat> target(rig.pose.size());
  for (auto _ : state) {
    RetargetGlm(rig, rig.pose, target);
    benchmark::DoNotOptimize(target.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

void Kernel(benchmark::State& state, Isa isa) {
  const KernelBenchRig& rig = RigFor(static_cast<size_t>(state.range(0)), isa);
  std::vector<Quat> target(rig.pose.size());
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
  state.SetLabel(std::string(IsaName(rigs.front().rig.table.isa)));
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
  const KernelBenchRig& rig = RigFor(static_cast<size_t>(state.range(0)), BestIsa());
  std::vector<Quat> target(rig.pose.size());
  for (auto _ : state) {
    CopyMemcpy(rig.pose, target);
    benchmark::DoNotOptimize(target.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

// Registered at run time: only the ISAs this CPU runs get GLM and kernel cases.
void RegisterAll() {
  benchmark::RegisterBenchmark("Naive", Naive)->Arg(16)->Arg(150)->Arg(1024);
  for (Isa isa : SupportedIsas()) {
    const std::string name(IsaName(isa));
    benchmark::RegisterBenchmark(("Glm/" + name).c_str(), Glm, isa)->Arg(16)->Arg(150)->Arg(1024);
    benchmark::RegisterBenchmark(("Kernel/" + name).c_str(), Kernel, isa)->Arg(16)->Arg(150)->Arg(1024);
  }
  benchmark::RegisterBenchmark("KernelCold", KernelCold)->Arg(150);
  benchmark::RegisterBenchmark("Memcpy", Memcpy)->Arg(16)->Arg(150)->Arg(1024);
}

}  // namespace
}  // namespace animera::bench

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  animera::bench::RegisterAll();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
