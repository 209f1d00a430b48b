// SPDX-License-Identifier: MIT
#include "timing/one_euro.h"

#include <cmath>
#include <numbers>

#include "timing/rotation_motion.h"

namespace animera::timing {
namespace {

double Alpha(double cutoff_hz, double dt) { return 1.0 / (1.0 + 1.0 / (2.0 * std::numbers::pi * cutoff_hz * dt)); }

}  // namespace

OneEuroFilter::OneEuroFilter(size_t joints, OneEuroOptions options) : options_(options), output_(joints), speed_(joints) {}

void OneEuroFilter::Filter(int64_t time_ns, std::span<Quat> rotations, Vec3& root) {
  if (rotations.size() != output_.size()) return;
  if (!started_ || time_ns <= last_ns_) {
    std::copy(rotations.begin(), rotations.end(), output_.begin());
    std::fill(speed_.begin(), speed_.end(), 0.0);
    root_ = root;
    root_speed_ = glm::dvec3(0.0);
    started_ = true;
    last_ns_ = time_ns;
    return;
  }
  const double dt = static_cast<double>(time_ns - last_ns_) * 1e-9;
  last_ns_ = time_ns;
  const double alpha_d = Alpha(options_.derivative_cutoff_hz, dt);
  for (size_t j = 0; j < rotations.size(); ++j) {
    const double speed = Angle(output_[j], rotations[j]) / dt;
    speed_[j] += alpha_d * (speed - speed_[j]);
    output_[j] = Slerp(output_[j], rotations[j], Alpha(options_.min_cutoff_hz + options_.beta * speed_[j], dt));
    rotations[j] = output_[j];
  }
  for (int a = 0; a < 3; ++a) {
    const double x = root[a], previous = root_[a];
    root_speed_[a] += alpha_d * (std::abs(x - previous) / dt - root_speed_[a]);
    // Root units are the skeleton's, so beta applies to them as they are; the cutoff starts where the
    // rotations' does.
    root_[a] = static_cast<float>(previous + Alpha(options_.min_cutoff_hz + options_.beta * root_speed_[a], dt) * (x - previous));
  }
  root = root_;
}

}  // namespace animera::timing
