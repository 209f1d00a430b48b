// SPDX-License-Identifier: MIT
//
// The block loop shared by every backend, written once over a backend's lane type so that the SIMD code
// reads like the scalar formula: target = A * source * C, two Hamilton products per joint.
// Everything here is a template: instantiated with a backend's lane type, which lives in that backend
// file's anonymous namespace, every instantiation has internal linkage and cannot leak ISA-specific code
// into other files (see block_view.h). Operations on F are found by argument-dependent lookup.
//
// A backend B provides:
//   B::F                      the lane type, with *, MulAdd(a, b, c) = a*b + c, MulSub(a, b, c) = a*b - c,
//                             NegMulAdd(a, b, c) = c - a*b, FlipSign(a, mask)
//   B::kWidth, B::kLanes      quaternions per block, 128-bit lanes per vector
//   B::Load(const float*)     W consecutive floats
//   B::LoadGathered(source, gather) -> SoaQuat<F>   W source quaternions in SoA position order
//   B::StoreInterleaved(float* out, SoaQuat<F>)     W quaternions, AoS, target order
//   B::StoreInterleaved(float* out, SoaQuat<F>, n)  only the first n (1..W) of them: the last block
#pragma once

#include "kernel/block_view.h"

template <class F>
struct SoaQuat {
  F x, y, z, w;
};

// Hamilton product a * b (b applied first), four fused operations per component.
template <class F>
inline SoaQuat<F> operator*(const SoaQuat<F>& a, const SoaQuat<F>& b) {
  return SoaQuat<F>{
      MulAdd(a.w, b.x, MulAdd(a.x, b.w, MulSub(a.y, b.z, a.z * b.y))),
      MulAdd(a.w, b.y, MulAdd(a.y, b.w, MulSub(a.z, b.x, a.x * b.z))),
      MulAdd(a.w, b.z, MulAdd(a.z, b.w, MulSub(a.x, b.y, a.y * b.x))),
      NegMulAdd(a.z, b.z, NegMulAdd(a.y, b.y, NegMulAdd(a.x, b.x, a.w * b.w))),
  };
}

template <class B, bool kMirror>
inline SoaQuat<typename B::F> ComputeBlock(const animera::BlockView& view, uint32_t block, const float* source) {
  constexpr uint32_t W = B::kWidth;
  const float* c = view.coefficients + static_cast<size_t>(block) * 8 * W;
  SoaQuat<typename B::F> k = B::LoadGathered(source, view.gather + static_cast<size_t>(block) * W);
  if constexpr (kMirror) {
    k.x = FlipSign(k.x, view.mirror_sign[0]);
    k.y = FlipSign(k.y, view.mirror_sign[1]);
    k.z = FlipSign(k.z, view.mirror_sign[2]);
  }
  const SoaQuat<typename B::F> a{B::Load(c), B::Load(c + W), B::Load(c + 2 * W), B::Load(c + 3 * W)};
  const SoaQuat<typename B::F> cr{B::Load(c + 4 * W), B::Load(c + 5 * W), B::Load(c + 6 * W),
                                  B::Load(c + 7 * W)};
  return a * k * cr;
}

template <class B, bool kMirror>
inline void RunBlocksWith(const animera::BlockView& view, const float* source, float* target) {
  constexpr uint32_t W = B::kWidth;
  if (view.block_count == 0) return;
  const uint32_t full = view.tail_lanes == W ? view.block_count : view.block_count - 1;
  for (uint32_t b = 0; b < full; ++b) {
    B::StoreInterleaved(target + static_cast<size_t>(b) * W * 4, ComputeBlock<B, kMirror>(view, b, source));
  }
  // A partial last block stores only its real joints, so the caller's buffer needs no padding.
  if (full != view.block_count) {
    B::StoreInterleaved(target + static_cast<size_t>(full) * W * 4, ComputeBlock<B, kMirror>(view, full, source),
                        view.tail_lanes);
  }
}

template <class B>
inline void RunBlocksDispatch(const animera::BlockView& view, const float* source, float* target) {
  if (view.mirror) {
    RunBlocksWith<B, true>(view, source, target);
  } else {
    RunBlocksWith<B, false>(view, source, target);
  }
}
