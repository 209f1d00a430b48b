// SPDX-License-Identifier: MIT
//
// What a SIMD backend sees of a retarget table: raw pointers and counts, nothing with inline code. The
// backends are compiled with ISA flags of their own (-mavx512f...), and any inline function they shared
// with the rest of the program could be emitted with those instructions and picked by the linker for
// everyone; keeping this interface plain data rules that out.
//
// Layout. Lanes come in blocks of W = LaneWidth(isa) = 4 * L target joints, L being the number of
// 128-bit lanes of the ISA's vector. Each block stores, for SoA position p in [0, W):
//   gather[p]              the source joint read at position p,
//   coefficients[k*W + p]  for k = 0..7: A.x A.y A.z A.w C.x C.y C.z C.w.
// Position p = 4*l + e (l: 128-bit lane, e: element) holds block target joint t = L*e + l. That order
// makes both transposes (AoS quaternions in, AoS quaternions out) stay inside 128-bit lanes, and lets
// the results leave as contiguous full-width stores in target order. The builder pads with identity.
#pragma once

#include <cstdint>

namespace animera {

struct BlockView {
  const float* coefficients = nullptr;  // block_count * 8 * W floats
  const uint32_t* gather = nullptr;     // block_count * W source joint indices
  uint32_t block_count = 0;
  uint32_t tail_lanes = 0;  // target joints in the last block, 1..W
  // Sign masks XORed into the source x, y, z (0 or 0x80000000): the handedness mirror. See docs/math.md.
  uint32_t mirror_sign[3] = {0, 0, 0};
  bool mirror = false;
};

// `source` and `target` are arrays of x,y,z,w floats; target holds at least the table's target joints.
void RunBlocksScalar(const BlockView& view, const float* source, float* target);
void RunBlocksAvx2(const BlockView& view, const float* source, float* target);
void RunBlocksAvx512(const BlockView& view, const float* source, float* target);

// The arithmetic peak probe for benchmarks: 12 independent multiply-add chains at the backend's width
// (covering FMA latency on two pipes) for `rounds` rounds, i.e. 12 * rounds vector operations. Returns a
// lane of the result so the work cannot be optimised away. Lives here to be compiled with the same flags.
float FmaChainsScalar(uint64_t rounds);
float FmaChainsAvx2(uint64_t rounds);
float FmaChainsAvx512(uint64_t rounds);

}  // namespace animera
