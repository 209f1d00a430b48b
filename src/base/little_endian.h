// SPDX-License-Identifier: MIT
//
// 64-bit integers as little-endian bytes, whatever the host's order: the shared key's nonces and the
// address tokens are byte strings on the wire.
#pragma once

#include <cstddef>
#include <cstdint>

namespace animera {

inline void StoreLe(uint64_t v, uint8_t* out) {
  for (size_t i = 0; i < 8; ++i) out[i] = static_cast<uint8_t>(v >> (8 * i));
}

inline uint64_t LoadLe(const uint8_t* in) {
  uint64_t v = 0;
  for (size_t i = 0; i < 8; ++i) v |= uint64_t{in[i]} << (8 * i);
  return v;
}

}  // namespace animera
