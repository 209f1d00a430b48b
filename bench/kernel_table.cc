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

// `body(n)` runs a variant n times in its own loop, so the call through std::function is paid once per
// sample and not in every call (at 16 joints it was a fifth of the kernel's time). Calibrated once to last
// about `seconds`; returns ns per call. A variant with a `probe` is the FMA probe, whose samples are
// converted to that ISA's bound per joint.
struct Timed {
  explicit Timed(std::function<void(uint64_t)> b, const FmaProbe* p = nullptr) : body(std::move(b)), probe(p) {}
  std::function<void(uint64_t)> body;
  const FmaProbe* probe = nullptr;
  uint64_t calls = 1;
  std::vector<double> samples;
};

void Calibrate(Timed& t, double seconds) {
  for (;;) {
    const auto start = std::chrono::steady_clock::now();
    t.body(t.calls);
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
  t.body(t.calls);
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
  const std::vector<Isa> isas = options.isas.empty() ? SupportedIsas() : options.isas;
  const size_t n = options.joints;
  // The same rig for every ISA (same seed), each laid out for its ISA; naive reads the first one's.
  std::vector<KernelBenchRig> rigs;
  rigs.reserve(isas.size());
  for (Isa isa : isas) rigs.push_back(MakeKernelBenchRig(n, isa));
  const KernelBenchRig& any = rigs.front();
  // Output 64-byte aligned, as the server lays out its outgoing frames: a misaligned 512-bit store
  // splits a cache line and costs the kernel about a third of its speed on current cores.
  AlignedVector<Quat> target(n);
  NaiveScratch scratch;
  scratch.source_world.resize(n);
  scratch.target_world.resize(n);

  KernelComparison result;
  result.joints = n;
  result.rounds = options.rounds;
  result.isas.resize(isas.size());
  {
    std::vector<Quat> naive(n), out(n);
    RetargetNaive(any, any.pose, naive, scratch);
    auto max_error = [&] {
      double e = 0;
      for (size_t j = 0; j < n; ++j) e = std::max(e, AngleBetween(naive[j], out[j]));
      return e;
    };
    for (size_t i = 0; i < isas.size(); ++i) {
      result.isas[i].isa = isas[i];
      RetargetKernel(rigs[i], rigs[i].pose, out);
      result.isas[i].max_kernel_error = max_error();
      RetargetGlm(rigs[i], rigs[i].pose, out);
      result.isas[i].max_glm_error = max_error();
    }
  }

  // Every variant takes its turn in each round: an ISA's GLM loop, kernel and FMA probe one after the
  // other, so a slow spell of a shared machine moves a ratio's two sides (and the bound) together.
  std::vector<FmaProbe> probes;
  for (Isa isa : isas) probes.push_back(FmaProbeFor(isa));
  volatile float probe_sink = 0;
  std::vector<Timed> variants;
  variants.emplace_back([&](uint64_t calls) {
    for (uint64_t k = 0; k < calls; ++k) RetargetNaive(any, any.pose, target, scratch), Escape(target.data());
  });
  variants.emplace_back([&](uint64_t calls) {
    for (uint64_t k = 0; k < calls; ++k) CopyMemcpy(any.pose, target), Escape(target.data());
  });
  for (size_t i = 0; i < isas.size(); ++i) {
    const KernelBenchRig* rig = &rigs[i];
    const FmaProbe* probe = &probes[i];
    variants.emplace_back([&, rig](uint64_t calls) {
      for (uint64_t k = 0; k < calls; ++k) RetargetGlm(*rig, rig->pose, target), Escape(target.data());
    });
    variants.emplace_back([&, rig](uint64_t calls) {
      for (uint64_t k = 0; k < calls; ++k) RetargetKernel(*rig, rig->pose, target), Escape(target.data());
    });
    variants.emplace_back([&, probe](uint64_t calls) {
      for (uint64_t k = 0; k < calls; ++k) probe_sink = probe_sink + probe->Run();
    }, probe);
  }
  for (Timed& t : variants) Calibrate(t, options.round_seconds);
  const double per_joint = 1.0 / static_cast<double>(std::max<size_t>(n, 1));
  for (int round = 0; round < options.rounds; ++round) {
    for (Timed& t : variants) {
      const double ns = Sample(t);
      t.samples.push_back(t.probe != nullptr ? t.probe->NsPerJoint(ns) : ns * per_joint);
    }
  }
  result.naive = Median(variants[0].samples);
  result.memcpy = Median(variants[1].samples);
  for (size_t i = 0; i < isas.size(); ++i) {
    result.isas[i].glm = Median(variants[2 + 3 * i].samples);
    result.isas[i].kernel = Median(variants[3 + 3 * i].samples);
    result.isas[i].fma_bound = Median(variants[4 + 3 * i].samples);
  }
  return result;
}

std::string FormatKernelComparison(const KernelComparison& r) {
  std::string s;
  char line[512];
  std::snprintf(line, sizeof line, "kernel benchmark: %zu joints, ns per joint, medians of %d interleaved rounds\n",
                r.joints, r.rounds);
  s += line;
  std::snprintf(line, sizeof line, "  %-8s %9s %9s %9s %9s %9s %13s %11s %11s\n", "isa", "naive", "glm", "kernel",
                "memcpy", "fma bound", "naive/kernel", "glm/kernel", "kernel/fma");
  s += line;
  for (const IsaComparison& i : r.isas) {
    std::snprintf(line, sizeof line, "  %-8s %9.4f %9.4f %9.4f %9.4f %9.4f %12.1fx %10.2fx %11.2f\n",
                  std::string(IsaName(i.isa)).c_str(), r.naive, i.glm, i.kernel, r.memcpy, i.fma_bound,
                  r.naive / i.kernel, i.glm / i.kernel, i.kernel / i.fma_bound);
    s += line;
  }
  s += "  glm and kernel are compiled per ISA with the same flags; naive (no ISA flags) and memcpy are one\n"
       "  measurement each, shown on every row\n";
  for (const IsaComparison& i : r.isas) {
    std::snprintf(line, sizeof line, "  %s vs naive max difference: kernel %.2e rad, glm %.2e rad\n",
                  std::string(IsaName(i.isa)).c_str(), i.max_kernel_error, i.max_glm_error);
    s += line;
  }
  std::snprintf(line, sizeof line,
                "{\"joints\":%zu,\"rounds\":%d,\"ns_per_joint\":{\"naive\":%.5f,\"memcpy\":%.5f},\"isas\":[", r.joints,
                r.rounds, r.naive, r.memcpy);
  s += line;
  for (size_t k = 0; k < r.isas.size(); ++k) {
    const IsaComparison& i = r.isas[k];
    std::snprintf(line, sizeof line,
                  "%s{\"isa\":\"%s\",\"ns_per_joint\":{\"glm\":%.5f,\"kernel\":%.5f},\"fma_bound_ns_per_joint\":%.5f,"
                  "\"naive_over_kernel\":%.2f,\"glm_over_kernel\":%.3f,\"kernel_over_fma_bound\":%.3f,"
                  "\"max_kernel_error_rad\":%.3g,\"max_glm_error_rad\":%.3g}",
                  k == 0 ? "" : ",", std::string(IsaName(i.isa)).c_str(), i.glm, i.kernel, i.fma_bound,
                  r.naive / i.kernel, i.glm / i.kernel, i.kernel / i.fma_bound, i.max_kernel_error, i.max_glm_error);
    s += line;
  }
  s += "]}\n";
  return s;
}

}  // namespace animera::bench
