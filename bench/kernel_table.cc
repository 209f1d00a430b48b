// SPDX-License-Identifier: MIT
#include "kernel_table.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <vector>

#include "base/aligned_allocator.h"
#include "kernel_competitors.h"

namespace animera::bench {
namespace {

// Runs `body` enough times to last about `seconds` (calibrated once), returns ns per call.
struct Timed {
  explicit Timed(std::function<void()> b) : body(std::move(b)) {}
  std::function<void()> body;
  uint64_t calls = 1;
  std::vector<double> samples;
};

void Calibrate(Timed& t, double seconds) {
  for (;;) {
    const auto start = std::chrono::steady_clock::now();
    for (uint64_t i = 0; i < t.calls; ++i) t.body();
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (elapsed >= seconds / 4 || t.calls > (1ull << 30)) {
      t.calls = std::max<uint64_t>(1, static_cast<uint64_t>(static_cast<double>(t.calls) * seconds / std::max(elapsed, 1e-9)));
      return;
    }
    t.calls *= 4;
  }
}

double Sample(Timed& t) {
  const auto start = std::chrono::steady_clock::now();
  for (uint64_t i = 0; i < t.calls; ++i) t.body();
  return std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - start).count() /
         static_cast<double>(t.calls);
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// Keeps the compiler from discarding results it can see are unused.
void Escape(const void* p) { asm volatile("" : : "g"(p) : "memory"); }

}  // namespace

KernelComparison CompareKernels(const KernelComparisonOptions& options) {
  const KernelBenchRig rig = MakeKernelBenchRig(options.joints, options.isa);
  const size_t n = options.joints;
  // Output 64-byte aligned, as the server lays out its outgoing frames: a misaligned 512-bit store
  // splits a cache line and costs the kernel about a third of its speed on current cores.
  AlignedVector<Quat> target(n);
  NaiveScratch scratch;
  scratch.source_world.resize(n);
  scratch.target_world.resize(n);

  KernelComparison result;
  result.isa = options.isa;
  result.joints = n;
  {
    std::vector<Quat> naive(n), kernel(n);
    RetargetNaive(rig, rig.pose, naive, scratch);
    RetargetKernel(rig, rig.pose, kernel);
    for (size_t j = 0; j < n; ++j) result.max_kernel_error = std::max(result.max_kernel_error, AngleBetween(naive[j], kernel[j]));
  }

  // The FMA probe takes its turn in the same rounds, so a slow spell of a shared machine moves the bound
  // with the kernels instead of only the kernels.
  const FmaProbe probe = FmaProbeFor(options.isa);
  volatile float probe_sink = 0;
  Timed variants[5] = {
      Timed([&] { RetargetNaive(rig, rig.pose, target, scratch); Escape(target.data()); }),
      Timed([&] { RetargetGlm(rig, rig.pose, target); Escape(target.data()); }),
      Timed([&] { RetargetKernel(rig, rig.pose, target); Escape(target.data()); }),
      Timed([&] { CopyMemcpy(rig.pose, target); Escape(target.data()); }),
      Timed([&] { probe_sink = probe_sink + probe.Run(); }),
  };
  for (Timed& t : variants) Calibrate(t, options.round_seconds);
  const double per_joint = 1.0 / static_cast<double>(std::max<size_t>(n, 1));
  for (int round = 0; round < options.rounds; ++round) {
    for (int v = 0; v < 4; ++v) variants[v].samples.push_back(Sample(variants[v]) * per_joint);
    variants[4].samples.push_back(probe.NsPerJoint(Sample(variants[4])));
  }
  result.naive = Median(variants[0].samples);
  result.glm = Median(variants[1].samples);
  result.kernel = Median(variants[2].samples);
  result.memcpy = Median(variants[3].samples);
  result.fma_bound = Median(variants[4].samples);
  return result;
}

std::string FormatKernelComparison(const KernelComparison& r) {
  std::string s;
  char line[512];
  std::snprintf(line, sizeof line, "kernel benchmark: %zu joints, isa %s, medians of interleaved rounds\n", r.joints,
                std::string(IsaName(r.isa)).c_str());
  s += line;
  std::snprintf(line, sizeof line, "  %-10s %12s %14s\n", "variant", "ns/joint", "vs kernel");
  s += line;
  const std::pair<const char*, double> rows[] = {{"naive", r.naive}, {"glm", r.glm}, {"kernel", r.kernel},
                                                 {"memcpy", r.memcpy}, {"fma bound", r.fma_bound}};
  for (const auto& [name, ns] : rows) {
    std::snprintf(line, sizeof line, "  %-10s %12.4f %13.2fx\n", name, ns, ns / r.kernel);
    s += line;
  }
  std::snprintf(line, sizeof line, "  kernel vs naive max difference: %.2e rad\n", r.max_kernel_error);
  s += line;
  std::snprintf(line, sizeof line,
                "{\"isa\":\"%s\",\"joints\":%zu,\"ns_per_joint\":{\"naive\":%.5f,\"glm\":%.5f,\"kernel\":%.5f,"
                "\"memcpy\":%.5f},\"fma_bound_ns_per_joint\":%.5f,\"naive_over_kernel\":%.2f,"
                "\"glm_over_kernel\":%.3f,\"kernel_over_fma_bound\":%.3f,\"max_kernel_error_rad\":%.3g}\n",
                std::string(IsaName(r.isa)).c_str(), r.joints, r.naive, r.glm, r.kernel, r.memcpy, r.fma_bound,
                r.naive / r.kernel, r.glm / r.kernel, r.kernel / r.fma_bound, r.max_kernel_error);
  s += line;
  return s;
}

}  // namespace animera::bench
