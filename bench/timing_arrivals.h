// SPDX-License-Identifier: MIT
//
// `animera bench timing`'s source and network: real captures on a drifting source clock, and the
// arrival models its delivery modes are judged on (timing_bench.h lists them). A model named
// "MODEL+Nms" is MODEL's arrivals N ms later, with jitter: each frame a further exponential delay of mean
// N/10 ms behind a queue that keeps order, as a network path with that one-way latency shows.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "base/result.h"
#include "io/formats.h"
#include "timing/rotation_motion.h"

namespace animera::bench::timing_model {

constexpr int64_t kLost = INT64_MIN;
constexpr double kDriftPpm = 30;                       // the source clock runs this much fast
constexpr int64_t kSourceEpoch = 1'000'000'000'000;    // and this far from the local clock
constexpr int64_t kStart = 5'000'000'000;              // local time of the first capture frame

double Percentile(std::vector<double> values, double q);

struct Capture {
  std::string name;
  Motion motion;
  // Source frame k is capture frame 2k, captured at local time kStart + 2k * frame_time.
  size_t source_frames() const { return (motion.frame_count() + 1) / 2; }
  int64_t source_period_ns() const { return std::llround(2 * motion.frame_time * 1e9); }
  int64_t LocalCapture(size_t k) const { return kStart + std::llround(static_cast<double>(2 * k) * motion.frame_time * 1e9); }
  // The true pose at local time `local`: the full-rate capture, slerped between its frames.
  void Truth(int64_t local, std::vector<Quat>& out) const {
    const double f = std::clamp(static_cast<double>(local - kStart) * 1e-9 / motion.frame_time, 0.0,
                                static_cast<double>(motion.frame_count() - 1));
    const size_t a = std::min(static_cast<size_t>(f), motion.frame_count() - 1), b = std::min(a + 1, motion.frame_count() - 1);
    const auto fa = motion.Frame(a), fb = motion.Frame(b);
    for (size_t j = 0; j < out.size(); ++j) out[j] = timing::Slerp(fa[j], fb[j], f - static_cast<double>(a));
  }
};

int64_t SourceClock(int64_t local);
int64_t LocalOfSource(int64_t source);

// Delays (capture to arrival) of real frames, in order.
Result<std::vector<int64_t>> ReadDelays(const std::string& path);
// `animera play` into `record --listen` on loopback for `seconds`: this machine's own jitter.
Result<std::vector<int64_t>> RecordRealDelays(const Capture& capture, const Skeleton& skeleton, double seconds);

// Local arrival time of each source frame of `capture` under `model` (kLost: never arrives).
std::vector<int64_t> Arrivals(const std::string& model, const Capture& capture, const std::vector<int64_t>& real,
                              double heavy_scale, uint32_t seed);
// Arrival intervals' deviation from nominal (sequence steps times the period), in order of sequence.
std::vector<double> IntervalDeviations(const std::vector<int64_t>& arrival, int64_t period);
double IntervalP95OverNominal(const std::vector<int64_t>& arrival, int64_t period);

}  // namespace animera::bench::timing_model
