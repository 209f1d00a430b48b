// SPDX-License-Identifier: MIT
//
// `animera bench kernel`: the four kernel variants timed side by side in one run, interleaved round by
// round so that a noisy neighbour hurts them alike, reported as medians with their ratios.
#pragma once

#include <string>

#include "kernel/isa.h"

namespace animera::bench {

struct KernelComparisonOptions {
  size_t joints = 150;
  Isa isa = Isa::kScalar;
  int rounds = 21;             // timed rounds per variant; the median is reported
  double round_seconds = 0.01; // length of one variant's round
};

struct KernelComparison {
  Isa isa = Isa::kScalar;
  size_t joints = 0;
  double naive = 0, glm = 0, kernel = 0, memcpy = 0;  // median ns per joint
  double fma_bound = 0;                               // ns per joint
  double max_kernel_error = 0;  // radians, kernel vs naive on the benchmark pose: all compute the same thing
};

KernelComparison CompareKernels(const KernelComparisonOptions& options);

// A table for people, then a blank line is not printed: the last line is one JSON object.
std::string FormatKernelComparison(const KernelComparison& result);

}  // namespace animera::bench
