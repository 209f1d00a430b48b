// SPDX-License-Identifier: MIT
//
// The scalar reference backend: the same block loop over four plain float lanes. It is the fallback on
// CPUs without AVX2 and, forced by ANIMERA_SCALAR_REFERENCE, the reference the SIMD backends are
// tested against.
#include <cstdint>
#include <cstring>

#include "kernel/block_loop.h"
#include "kernel/block_view.h"

namespace {

struct F {
  float v[4];
};
inline F operator*(const F& a, const F& b) { return F{{a.v[0] * b.v[0], a.v[1] * b.v[1], a.v[2] * b.v[2], a.v[3] * b.v[3]}}; }
inline F MulAdd(const F& a, const F& b, const F& c) {
  F r;
  for (int i = 0; i < 4; ++i) r.v[i] = a.v[i] * b.v[i] + c.v[i];
  return r;
}
inline F MulSub(const F& a, const F& b, const F& c) {
  F r;
  for (int i = 0; i < 4; ++i) r.v[i] = a.v[i] * b.v[i] - c.v[i];
  return r;
}
inline F NegMulAdd(const F& a, const F& b, const F& c) {
  F r;
  for (int i = 0; i < 4; ++i) r.v[i] = c.v[i] - a.v[i] * b.v[i];
  return r;
}
inline F FlipSign(const F& a, uint32_t mask) {
  F r;
  for (int i = 0; i < 4; ++i) {
    uint32_t bits;
    std::memcpy(&bits, &a.v[i], 4);
    bits ^= mask;
    std::memcpy(&r.v[i], &bits, 4);
  }
  return r;
}

struct Scalar {
  using F = ::F;
  static constexpr uint32_t kWidth = 4;
  static constexpr uint32_t kLanes = 1;
  static F Load(const float* p) { return F{{p[0], p[1], p[2], p[3]}}; }
  static SoaQuat<F> LoadGathered(const float* source, const uint32_t* gather) {
    SoaQuat<F> q;
    for (int e = 0; e < 4; ++e) {
      const float* s = source + static_cast<size_t>(gather[e]) * 4;
      q.x.v[e] = s[0], q.y.v[e] = s[1], q.z.v[e] = s[2], q.w.v[e] = s[3];
    }
    return q;
  }
  static void StoreInterleaved(float* out, const SoaQuat<F>& q, uint32_t count = 4) {
    for (uint32_t e = 0; e < count; ++e) {
      out[4 * e + 0] = q.x.v[e], out[4 * e + 1] = q.y.v[e], out[4 * e + 2] = q.z.v[e], out[4 * e + 3] = q.w.v[e];
    }
  }
};

}  // namespace

namespace animera {

void RunBlocksScalar(const BlockView& view, const float* source, float* target) {
  RunBlocksDispatch<Scalar>(view, source, target);
}


float FmaChainsScalar(uint64_t rounds) {
  F acc[12];
  const F m{{0.999f, 0.999f, 0.999f, 0.999f}}, a{{0.001f, 0.001f, 0.001f, 0.001f}};
  for (F& x : acc) x = m;
  for (uint64_t r = 0; r < rounds; ++r) {
    for (F& x : acc) x = MulAdd(x, m, a);
  }
  float sum = 0;
  for (const F& x : acc) sum += x.v[0];
  return sum;
}

}  // namespace animera
