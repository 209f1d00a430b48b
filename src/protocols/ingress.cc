// SPDX-License-Identifier: MIT
#include "protocols/ingress.h"

#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#include <xmmintrin.h>
#endif

namespace animera {
namespace {

// The common case in one branch-free pass: every rotation's squared norm within 1.5e-7 of 1 in float.
// NaN and infinity fail the test (comparisons with NaN are false) and are told apart by the exact
// pass; so are rotations nearly but not quite unit. Four quaternions at a time, transposed to
// x, y, z, w lanes: baseline x86-64 has SSE2, so this needs no dispatch.
bool AllUnit(std::span<const Quat> rotations) {
  constexpr float kSlack = 1.5e-7f;
  size_t i = 0;
  bool unit = true;
#if defined(__SSE2__)
  const __m128 lo = _mm_set1_ps(1.0f - kSlack), hi = _mm_set1_ps(1.0f + kSlack);
  __m128 all = _mm_castsi128_ps(_mm_set1_epi32(-1));
  const float* f = reinterpret_cast<const float*>(rotations.data());
  for (; i + 4 <= rotations.size(); i += 4, f += 16) {
    __m128 a = _mm_loadu_ps(f), b = _mm_loadu_ps(f + 4), c = _mm_loadu_ps(f + 8), d = _mm_loadu_ps(f + 12);
    _MM_TRANSPOSE4_PS(a, b, c, d);
    const __m128 n2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(a, a), _mm_mul_ps(b, b)), _mm_add_ps(_mm_mul_ps(c, c), _mm_mul_ps(d, d)));
    all = _mm_and_ps(all, _mm_and_ps(_mm_cmpge_ps(n2, lo), _mm_cmple_ps(n2, hi)));
  }
  unit = _mm_movemask_ps(all) == 0xF;
#endif
  for (; i < rotations.size(); ++i) {
    const Quat& q = rotations[i];
    const float n2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
    unit &= (n2 >= 1.0f - kSlack) & (n2 <= 1.0f + kSlack);
  }
  return unit;
}

}  // namespace

DropReason CheckRotations(std::span<Quat> rotations) {
  if (AllUnit(rotations)) return DropReason::kNone;
  // The exact pass, in double: a float norm and reciprocal each add rounding, and renormalising in
  // float left results up to 1.5e-7 from unit, farther than the float rounding of a unit quaternion
  // (6e-8). Squares of floats cannot overflow a double, so huge components are caught by the range test.
  constexpr double t = kNormTolerance;
  constexpr double lo = (1 - t) * (1 - t), hi = (1 + t) * (1 + t);
  // |n - 1| <= 1e-7: already unit to float precision, and its bits are left alone.
  constexpr double kUnit2 = 2e-7;
  for (Quat& q : rotations) {
    if (!IsFinite(q)) return DropReason::kNonFinite;
    const double x = q.x, y = q.y, z = q.z, w = q.w;
    const double n2 = x * x + y * y + z * z + w * w;
    // |n - 1| <= t  <=>  (1 - t)^2 <= n^2 <= (1 + t)^2, checked without a square root for the common case.
    if (n2 < lo || n2 > hi) return DropReason::kNotNormalized;
    if (std::abs(n2 - 1.0) > kUnit2) {
      const double inv = 1.0 / std::sqrt(n2);
      q = Quat{static_cast<float>(x * inv), static_cast<float>(y * inv), static_cast<float>(z * inv),
                        static_cast<float>(w * inv)};
    }
  }
  return DropReason::kNone;
}

}  // namespace animera
