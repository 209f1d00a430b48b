// SPDX-License-Identifier: MIT
// Animation keys sampled at frame times (key_sampling.h).
#include "io/key_sampling.h"

#include <algorithm>

#include "math/slerp.h"

namespace animera {
namespace {

// Where t falls: the key k with times[k] <= t < times[k + 1] and how far along, or a key at either end,
// held (formats hold the first and last values outside the keys).
struct Position {
  size_t key = 0;
  double u = 0;       // 0..1 within [times[key], times[key + 1]]
  bool held = false;  // at or outside an end: the value of `key`, no interpolation
};

Position Locate(const std::vector<double>& times, double t) {
  if (times.size() == 1 || t <= times.front()) return {0, 0, true};
  if (t >= times.back()) return {times.size() - 1, 0, true};
  const size_t k = static_cast<size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin()) - 1;
  const double span = times[k + 1] - times[k];
  return {k, span > 0 ? (t - times[k]) / span : 1.0, false};
}

// glTF's CUBICSPLINE between keys k and k + 1 for component `i` of an element: the Hermite basis with
// the tangents scaled by the keys' interval.
double Hermite(const KeyTrack& s, size_t k, double u, int i) {
  const size_t w = static_cast<size_t>(s.width);
  const double span = s.times[k + 1] - s.times[k];
  const double p0 = s.values[(3 * k + 1) * w + i], m0 = span * s.values[(3 * k + 2) * w + i];
  const double p1 = s.values[(3 * (k + 1) + 1) * w + i], m1 = span * s.values[(3 * (k + 1)) * w + i];
  const double u2 = u * u, u3 = u2 * u;
  return (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1 + (u3 - u2) * m1;
}

}  // namespace

glm::dvec3 SampleVector(const KeyTrack& s, double t) {
  const Position p = Locate(s.times, t);
  const auto value = [&](size_t key) { return s.Vector(s.ValueElement(key)); };
  if (p.held || s.interpolation == KeyInterpolation::kStep) return value(p.key);
  if (s.interpolation == KeyInterpolation::kCubic) {
    return glm::dvec3(Hermite(s, p.key, p.u, 0), Hermite(s, p.key, p.u, 1), Hermite(s, p.key, p.u, 2));
  }
  return glm::mix(value(p.key), value(p.key + 1), p.u);
}

glm::dquat SampleRotation(const KeyTrack& s, double t) {
  const Position p = Locate(s.times, t);
  const auto value = [&](size_t key) { return glm::normalize(s.Rotation(s.ValueElement(key))); };
  if (p.held || s.interpolation == KeyInterpolation::kStep) return value(p.key);
  if (s.interpolation == KeyInterpolation::kCubic) {
    const glm::dquat q(Hermite(s, p.key, p.u, 3), Hermite(s, p.key, p.u, 0), Hermite(s, p.key, p.u, 1),
                       Hermite(s, p.key, p.u, 2));
    const double norm = glm::length(q);
    return norm > 1e-9 ? q / norm : value(p.key);
  }
  return Slerp(value(p.key), value(p.key + 1), p.u);
}

}  // namespace animera
