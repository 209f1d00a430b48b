// SPDX-License-Identifier: MIT
//
// The One-Euro filter (Casiez, Roussel, Vogel, CHI 2012) on each joint's rotation: a low-pass filter
// whose cutoff rises with the joint's speed, so a joint at rest is steadied and a fast one keeps up.
// Per joint and per frame, with dt the time since the previous frame (seconds):
//   alpha(fc) = 1 / (1 + 1 / (2 pi fc dt))
//   speed     = angle(previous output, input) / dt                  (radians per second)
//   dspeed    = dspeed + alpha(derivative_cutoff_hz) (speed - dspeed)
//   cutoff    = min_cutoff_hz + beta * dspeed
//   output    = Slerp(previous output, input, alpha(cutoff))
// On one axis this is the scalar filter on the angle exactly (tests/timing_parts_test.cc checks it so).
// Storage is allocated by the constructor; Filter allocates nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "math/quat.h"

namespace animera::timing {

struct OneEuroOptions {
  double min_cutoff_hz = 1.5;
  double beta = 0.5;  // per radian per second
  double derivative_cutoff_hz = 1.0;
  friend bool operator==(const OneEuroOptions&, const OneEuroOptions&) = default;
};

class OneEuroFilter {
 public:
  OneEuroFilter(size_t joints, OneEuroOptions options);

  // Filters one frame in place. The first frame (and the first after Reset, or after time went
  // backwards) passes unchanged. The root translation goes through the same filter per axis.
  void Filter(int64_t time_ns, std::span<Quat> rotations, Vec3& root);
  void Reset() { started_ = false; }
  // The timeline's origin moved (the clock mapping restarted).
  void Shift(int64_t delta_ns) { last_ns_ += delta_ns; }

 private:
  OneEuroOptions options_;
  bool started_ = false;
  int64_t last_ns_ = 0;
  std::vector<Quat> output_;
  std::vector<double> speed_;
  Vec3 root_{0.0f};
  glm::dvec3 root_speed_{0.0};
};

}  // namespace animera::timing
