// SPDX-License-Identifier: MIT
//
// The instruction sets the retarget kernel has backends for, and which of them this CPU runs. One
// binary carries all of them; the best supported one is picked at run time.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace animera {

enum class Isa : uint8_t { kScalar, kAvx2, kAvx512 };

std::string_view IsaName(Isa isa);  // "scalar", "avx2", "avx512"
std::optional<Isa> ParseIsa(std::string_view name);

// Quaternions processed per SIMD block: 4 for the scalar reference, 8 for AVX2, 16 for AVX-512.
uint32_t LaneWidth(Isa isa);

// True when this build has the backend and this CPU (and OS) can run it.
bool IsaSupported(Isa isa);
std::vector<Isa> SupportedIsas();

// The widest supported ISA, unless the environment variable ANIMERA_ISA names a supported one.
Isa BestIsa();

}  // namespace animera
