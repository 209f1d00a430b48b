// SPDX-License-Identifier: MIT
//
// The GLM competitor built once per ISA, as the kernel's backends are, so that each kernel backend is
// timed against GLM compiled with the same -m flags. What the per-ISA files see: raw pointers and a
// count, nothing with inline code, for the reason src/kernel/block_view.h gives.
//
// GLM itself is the harder part. It is header-only: glm::quat's product is an inline template, and the
// rest of the program (kernel_competitors.cc among others) instantiates the very same glm::qua<float>
// functions without ISA flags. Any out-of-line copy glm_avx2.cc or glm_avx512.cc emitted would be a weak
// (COMDAT) symbol, and the linker keeps one copy for the whole program, possibly the AVX-512 one, which
// then runs in baseline code on a CPU without AVX-512. An unoptimised build emits every one of them, an
// optimised one whichever the inliner declines. So both files define GLM_FORCE_INLINE before their first
// include: GLM then declares each of its functions always_inline, GCC inlines every call and emits no
// copy (a call it cannot inline is a compile error; taking a GLM function's address would emit a copy
// again, which the check shows). Check: `nm -C bench/CMakeFiles/animera_bench_kernels.dir/glm_avx*.cc.o`
// lists one defined symbol per file, RetargetGlmAvx2 or RetargetGlmAvx512, and nothing from glm or std;
// without GLM_FORCE_INLINE, at -O0, it lists glm::operator* and glm::qua::operator*= as W.
// GLM_FORCE_INLINE leaves GCC's code for the loop as it was, register names aside. A wrapper type local
// to each file (glm::qua<Wrapper>, internal linkage by construction) was tried and rejected: GCC
// vectorizes that product differently (80 instead of 61 instructions for the function with -mavx2), so
// it would no longer time the code GLM users get.
#pragma once

#include <cstddef>
#include <cstdint>

namespace animera::bench {

// Per target joint j: A = a[4j..4j+3], C = c[4j..4j+3], source joint read[j]. All quaternions x,y,z,w.
struct GlmView {
  const float* a = nullptr;
  const float* c = nullptr;
  const uint32_t* read = nullptr;
  size_t count = 0;  // target joints
};

// target[j] = A_j * source[read[j]] * C_j with glm::quat, one joint at a time. Call only after
// IsaSupported(Isa::kAvx2) / IsaSupported(Isa::kAvx512); they exist only where ANIMERA_HAVE_X86_SIMD is
// defined.
void RetargetGlmAvx2(const GlmView& view, const float* source, float* target);
void RetargetGlmAvx512(const GlmView& view, const float* source, float* target);

}  // namespace animera::bench
