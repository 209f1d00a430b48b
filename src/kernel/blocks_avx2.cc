// SPDX-License-Identifier: MIT
//
// AVX2 + FMA backend: 8 quaternions per block, two 128-bit lanes per vector. Compiled with -mavx2 -mfma
// and only called after IsaSupported(Isa::kAvx2).
#include <immintrin.h>

#include <cstdint>

#include "kernel/block_loop.h"
#include "kernel/block_view.h"

namespace {

struct F {
  __m256 v;
};
inline F operator*(F a, F b) { return F{_mm256_mul_ps(a.v, b.v)}; }
inline F MulAdd(F a, F b, F c) { return F{_mm256_fmadd_ps(a.v, b.v, c.v)}; }
inline F MulSub(F a, F b, F c) { return F{_mm256_fmsub_ps(a.v, b.v, c.v)}; }
inline F NegMulAdd(F a, F b, F c) { return F{_mm256_fnmadd_ps(a.v, b.v, c.v)}; }
inline F FlipSign(F a, uint32_t mask) {
  return F{_mm256_xor_ps(a.v, _mm256_castsi256_ps(_mm256_set1_epi32(static_cast<int>(mask))))};
}

// In-lane 4x4 transpose: turns four vectors of quaternions into x, y, z, w vectors and back (it is its
// own inverse).
inline void Transpose(__m256& a, __m256& b, __m256& c, __m256& d) {
  const __m256 t0 = _mm256_unpacklo_ps(a, b), t1 = _mm256_unpackhi_ps(a, b);
  const __m256 t2 = _mm256_unpacklo_ps(c, d), t3 = _mm256_unpackhi_ps(c, d);
  a = _mm256_castpd_ps(_mm256_unpacklo_pd(_mm256_castps_pd(t0), _mm256_castps_pd(t2)));
  b = _mm256_castpd_ps(_mm256_unpackhi_pd(_mm256_castps_pd(t0), _mm256_castps_pd(t2)));
  c = _mm256_castpd_ps(_mm256_unpacklo_pd(_mm256_castps_pd(t1), _mm256_castps_pd(t3)));
  d = _mm256_castpd_ps(_mm256_unpackhi_pd(_mm256_castps_pd(t1), _mm256_castps_pd(t3)));
}

struct Avx2 {
  using F = ::F;
  static constexpr uint32_t kWidth = 8;
  static constexpr uint32_t kLanes = 2;
  static F Load(const float* p) { return F{_mm256_loadu_ps(p)}; }
  static __m256 LoadPair(const float* source, uint32_t low, uint32_t high) {
    const __m256 v = _mm256_castps128_ps256(_mm_loadu_ps(source + static_cast<size_t>(low) * 4));
    return _mm256_insertf128_ps(v, _mm_loadu_ps(source + static_cast<size_t>(high) * 4), 1);
  }
  static SoaQuat<F> LoadGathered(const float* source, const uint32_t* g) {
    // Vector e holds the quaternions for SoA positions e (low lane) and 4 + e (high lane).
    __m256 x = LoadPair(source, g[0], g[4]), y = LoadPair(source, g[1], g[5]);
    __m256 z = LoadPair(source, g[2], g[6]), w = LoadPair(source, g[3], g[7]);
    Transpose(x, y, z, w);
    return SoaQuat<F>{F{x}, F{y}, F{z}, F{w}};
  }
  static void StoreInterleaved(float* out, const SoaQuat<F>& q) {
    __m256 a = q.x.v, b = q.y.v, c = q.z.v, d = q.w.v;
    Transpose(a, b, c, d);
    _mm256_storeu_ps(out, a);
    _mm256_storeu_ps(out + 8, b);
    _mm256_storeu_ps(out + 16, c);
    _mm256_storeu_ps(out + 24, d);
  }
  static void StoreInterleaved(float* out, const SoaQuat<F>& q, uint32_t count) {
    __m256 v[4] = {q.x.v, q.y.v, q.z.v, q.w.v};
    Transpose(v[0], v[1], v[2], v[3]);
    // Vector k holds quaternions 2k and 2k+1; lanes past `count` quaternions are masked off.
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    for (uint32_t k = 0; k < 4; ++k) {
      const int floats = 4 * static_cast<int>(count) - 8 * static_cast<int>(k);
      _mm256_maskstore_ps(out + 8 * k, _mm256_cmpgt_epi32(_mm256_set1_epi32(floats), lane), v[k]);
    }
  }
};

}  // namespace

namespace animera {

void RunBlocksAvx2(const BlockView& view, const float* source, float* target) {
  RunBlocksDispatch<Avx2>(view, source, target);
}


float FmaChainsAvx2(uint64_t rounds) {
  __m256 acc[12];
  const __m256 m = _mm256_set1_ps(0.999f), a = _mm256_set1_ps(0.001f);
  for (__m256& x : acc) x = m;
  for (uint64_t r = 0; r < rounds; ++r) {
    for (__m256& x : acc) x = _mm256_fmadd_ps(x, m, a);
  }
  __m256 sum = acc[0];
  for (int i = 1; i < 12; ++i) sum = _mm256_add_ps(sum, acc[i]);
  return _mm256_cvtss_f32(sum);
}

}  // namespace animera
