// SPDX-License-Identifier: MIT
//
// `animera bench kernel`: the kernel variants timed side by side in one run, interleaved round by round
// so that a noisy neighbour hurts them alike, reported as medians with their ratios. The GLM loop and
// the kernel are timed once per ISA, each compiled with that ISA's flags, so each ratio compares code
// built for the same instructions.
#pragma once

#include <string>
#include <vector>

#include "kernel/isa.h"

namespace animera::bench {

struct KernelComparisonOptions {
  size_t joints = 150;
  std::vector<Isa> isas;       // the ISAs compared, each supported here; empty: every supported one
  // Many short rounds: on a shared machine a round the scheduler interrupts is an outlier the median
  // drops, and at 0.5 ms few are (at 10 ms, with a parallel build running, most were).
  int rounds = 201;              // timed rounds per variant; the median is reported
  double round_seconds = 0.0005; // length of one variant's round
};

// One ISA: the GLM loop and the kernel backend compiled with the same flags, and the FMA bound at the
// ISA's width, all from the same rounds as the rest.
struct IsaComparison {
  Isa isa = Isa::kScalar;
  double glm = 0, kernel = 0;  // median ns per joint
  double fma_bound = 0;        // ns per joint
  // Radians, against naive on the benchmark pose: all variants compute the same thing.
  double max_kernel_error = 0, max_glm_error = 0;
};

struct KernelComparison {
  size_t joints = 0;
  int rounds = 0;
  // Median ns per joint of the variants that are the same for every ISA: naive is built for baseline
  // x86-64, memcpy is the C library's (which picks its own instructions at run time).
  double naive = 0, memcpy = 0;
  std::vector<IsaComparison> isas;  // in the order asked for
};

KernelComparison CompareKernels(const KernelComparisonOptions& options);

// A table for people, one row per ISA, then one JSON object on the last line.
std::string FormatKernelComparison(const KernelComparison& result);

}  // namespace animera::bench
