// SPDX-License-Identifier: MIT
//
// A fixed-size log-linear histogram of nanosecond durations: recording is a few instructions and never
// allocates, so it can sit in the frame loop. Values are kept to under 1% (128 sub-buckets per power of
// two) from 1 ns up to ~9 s; anything longer lands in the last bucket (and max() is exact).
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>

namespace animera {

class LatencyHistogram {
 public:
  static constexpr int kSubBits = 7;                    // 128 sub-buckets per power of two
  static constexpr int kSub = 1 << kSubBits;
  static constexpr int kOctaves = 34 - kSubBits;        // up to 2^34 ns ~ 17 s
  static constexpr int kBuckets = kSub + kOctaves * kSub;

  void Record(uint64_t ns) {
    ++counts_[Index(ns)];
    ++count_;
    max_ = std::max(max_, ns);
    min_ = std::min(min_, ns);
    sum_ += ns;
  }

  uint64_t count() const { return count_; }
  uint64_t max() const { return count_ ? max_ : 0; }
  uint64_t min() const { return count_ ? min_ : 0; }
  double mean() const { return count_ ? static_cast<double>(sum_) / static_cast<double>(count_) : 0.0; }

  // The value at quantile q in [0, 1]: the upper edge of the bucket holding that rank, clamped to max().
  uint64_t Percentile(double q) const {
    if (count_ == 0) return 0;
    const uint64_t rank = std::max<uint64_t>(1, static_cast<uint64_t>(q * static_cast<double>(count_) + 0.5));
    uint64_t seen = 0;
    for (int i = 0; i < kBuckets; ++i) {
      seen += counts_[i];
      if (seen >= rank) return std::min(UpperEdge(i), max_);
    }
    return max_;
  }

  void Merge(const LatencyHistogram& other) {
    for (int i = 0; i < kBuckets; ++i) counts_[i] += other.counts_[i];
    count_ += other.count_;
    sum_ += other.sum_;
    max_ = std::max(max_, other.max_);
    min_ = std::min(min_, other.min_);
  }
  void Clear() { *this = LatencyHistogram(); }

 private:
  static int Index(uint64_t ns) {
    if (ns < kSub) return static_cast<int>(ns);
    const int octave = static_cast<int>(std::bit_width(ns)) - 1 - kSubBits;  // >= 0
    if (octave >= kOctaves) return kBuckets - 1;
    const int sub = static_cast<int>((ns >> octave) & (kSub - 1));
    return kSub + octave * kSub + sub;
  }
  static uint64_t UpperEdge(int index) {
    if (index < kSub) return static_cast<uint64_t>(index);
    const int octave = (index - kSub) / kSub;
    const uint64_t sub = static_cast<uint64_t>((index - kSub) % kSub) + kSub;
    return ((sub + 1) << octave) - 1;
  }

  std::array<uint64_t, kBuckets> counts_{};
  uint64_t count_ = 0, sum_ = 0, max_ = 0, min_ = UINT64_MAX;
};

}  // namespace animera
