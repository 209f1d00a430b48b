// SPDX-License-Identifier: MIT
//
// AVX-512 backend: 16 quaternions per block, four 128-bit lanes per vector. Compiled with -mavx512f
// -mavx512vl -mavx512dq -mfma and only called after IsaSupported(Isa::kAvx512).
#include <immintrin.h>

#include <cstdint>

#include "kernel/block_loop.h"
#include "kernel/block_view.h"

namespace {

struct F {
  __m512 v;
};
inline F operator*(F a, F b) { return F{_mm512_mul_ps(a.v, b.v)}; }
inline F MulAdd(F a, F b, F c) { return F{_mm512_fmadd_ps(a.v, b.v, c.v)}; }
inline F MulSub(F a, F b, F c) { return F{_mm512_fmsub_ps(a.v, b.v, c.v)}; }
inline F NegMulAdd(F a, F b, F c) { return F{_mm512_fnmadd_ps(a.v, b.v, c.v)}; }
inline F FlipSign(F a, uint32_t mask) {
  return F{_mm512_xor_ps(a.v, _mm512_castsi512_ps(_mm512_set1_epi32(static_cast<int>(mask))))};
}

// In-lane 4x4 transpose, its own inverse (see blocks_avx2.cc).
inline void Transpose(__m512& a, __m512& b, __m512& c, __m512& d) {
  const __m512 t0 = _mm512_unpacklo_ps(a, b), t1 = _mm512_unpackhi_ps(a, b);
  const __m512 t2 = _mm512_unpacklo_ps(c, d), t3 = _mm512_unpackhi_ps(c, d);
  a = _mm512_castpd_ps(_mm512_unpacklo_pd(_mm512_castps_pd(t0), _mm512_castps_pd(t2)));
  b = _mm512_castpd_ps(_mm512_unpackhi_pd(_mm512_castps_pd(t0), _mm512_castps_pd(t2)));
  c = _mm512_castpd_ps(_mm512_unpacklo_pd(_mm512_castps_pd(t1), _mm512_castps_pd(t3)));
  d = _mm512_castpd_ps(_mm512_unpackhi_pd(_mm512_castps_pd(t1), _mm512_castps_pd(t3)));
}

struct Avx512 {
  using F = ::F;
  static constexpr uint32_t kWidth = 16;
  static constexpr uint32_t kLanes = 4;
  static F Load(const float* p) { return F{_mm512_loadu_ps(p)} ; }
  static __m512 LoadQuad(const float* s, const uint32_t* g) {
    // Lane l takes the quaternion for SoA position 4*l + e; g points at position e.
    __m512 v = _mm512_castps128_ps512(_mm_loadu_ps(s + static_cast<size_t>(g[0]) * 4));
    v = _mm512_insertf32x4(v, _mm_loadu_ps(s + static_cast<size_t>(g[4]) * 4), 1);
    v = _mm512_insertf32x4(v, _mm_loadu_ps(s + static_cast<size_t>(g[8]) * 4), 2);
    return _mm512_insertf32x4(v, _mm_loadu_ps(s + static_cast<size_t>(g[12]) * 4), 3);
  }
  static SoaQuat<F> LoadGathered(const float* source, const uint32_t* g) {
    __m512 x = LoadQuad(source, g), y = LoadQuad(source, g + 1);
    __m512 z = LoadQuad(source, g + 2), w = LoadQuad(source, g + 3);
    Transpose(x, y, z, w);
    return SoaQuat<F>{F{x}, F{y}, F{z}, F{w}};
  }
  static void StoreInterleaved(float* out, const SoaQuat<F>& q) {
    __m512 a = q.x.v, b = q.y.v, c = q.z.v, d = q.w.v;
    Transpose(a, b, c, d);
    _mm512_storeu_ps(out, a);
    _mm512_storeu_ps(out + 16, b);
    _mm512_storeu_ps(out + 32, c);
    _mm512_storeu_ps(out + 48, d);
  }
  static void StoreInterleaved(float* out, const SoaQuat<F>& q, uint32_t count) {
    __m512 v[4] = {q.x.v, q.y.v, q.z.v, q.w.v};
    Transpose(v[0], v[1], v[2], v[3]);
    // Vector k holds quaternions 4k..4k+3; masked stores write none of the others (and never fault).
    for (uint32_t k = 0; k < 4; ++k) {
      const uint32_t n = count > 4 * k ? (count - 4 * k < 4 ? count - 4 * k : 4) : 0;
      _mm512_mask_storeu_ps(out + 16 * k, static_cast<__mmask16>((1u << (4 * n)) - 1), v[k]);
    }
  }
};

}  // namespace

namespace animera {

void RunBlocksAvx512(const BlockView& view, const float* source, float* target) {
  RunBlocksDispatch<Avx512>(view, source, target);
}


float FmaChainsAvx512(uint64_t rounds) {
  __m512 acc[12];
  const __m512 m = _mm512_set1_ps(0.999f), a = _mm512_set1_ps(0.001f);
  for (__m512& x : acc) x = m;
  for (uint64_t r = 0; r < rounds; ++r) {
    for (__m512& x : acc) x = _mm512_fmadd_ps(x, m, a);
  }
  __m512 sum = acc[0];
  for (int i = 1; i < 12; ++i) sum = _mm512_add_ps(sum, acc[i]);
  return _mm512_cvtss_f32(sum);
}

}  // namespace animera
