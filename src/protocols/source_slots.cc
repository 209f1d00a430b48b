// SPDX-License-Identifier: MIT
#include "protocols/source_slots.h"

#include <random>

namespace animera {

uint64_t NewSession() {
  std::random_device device;
  uint64_t s = 0;
  while (s == 0) s = (static_cast<uint64_t>(device()) << 32) ^ device();
  return s;
}

}  // namespace animera
