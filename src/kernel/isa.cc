// SPDX-License-Identifier: MIT
#include "kernel/isa.h"

#include <cstdlib>

namespace animera {

std::string_view IsaName(Isa isa) {
  switch (isa) {
    case Isa::kScalar: return "scalar";
    case Isa::kAvx2: return "avx2";
    case Isa::kAvx512: return "avx512";
  }
  return "?";
}

std::optional<Isa> ParseIsa(std::string_view name) {
  for (Isa isa : {Isa::kScalar, Isa::kAvx2, Isa::kAvx512}) {
    if (IsaName(isa) == name) return isa;
  }
  return std::nullopt;
}

uint32_t LaneWidth(Isa isa) {
  switch (isa) {
    case Isa::kScalar: return 4;
    case Isa::kAvx2: return 8;
    case Isa::kAvx512: return 16;
  }
  return 4;
}

bool IsaSupported(Isa isa) {
  switch (isa) {
    case Isa::kScalar: return true;
#if defined(ANIMERA_HAVE_X86_SIMD)
    // GCC's checks read CPUID and also XCR0, so a CPU whose OS does not save the wide registers
    // counts as unsupported.
    case Isa::kAvx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case Isa::kAvx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
             __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("fma");
#else
    case Isa::kAvx2:
    case Isa::kAvx512: return false;
#endif
  }
  return false;
}

std::vector<Isa> SupportedIsas() {
  std::vector<Isa> isas;
  for (Isa isa : {Isa::kScalar, Isa::kAvx2, Isa::kAvx512}) {
    if (IsaSupported(isa)) isas.push_back(isa);
  }
  return isas;
}

Isa BestIsa() {
  if (const char* forced = std::getenv("ANIMERA_ISA")) {
    if (const std::optional<Isa> isa = ParseIsa(forced); isa && IsaSupported(*isa)) return *isa;
  }
  if (IsaSupported(Isa::kAvx512)) return Isa::kAvx512;
  if (IsaSupported(Isa::kAvx2)) return Isa::kAvx2;
  return Isa::kScalar;
}

}  // namespace animera
