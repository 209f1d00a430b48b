// SPDX-License-Identifier: MIT
//
// A received datagram as every ingress decoder and the engine see it, and the limits every protocol
// shares.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "net/endpoint.h"

namespace animera {

inline constexpr size_t kMaxDatagram = 65507;  // the largest UDP payload over IPv4
inline constexpr size_t kMaxJoints = 1024;     // the most joints a skeleton may have on any wire

struct Datagram {
  std::span<uint8_t> bytes;  // mutable: the receive slab is ours, so poses may be renormalised in place
  net::Endpoint from;
  uint64_t receive_ns = 0;   // CLOCK_MONOTONIC
  bool truncated = false;    // larger than the receive slot: cut by the kernel
  uint8_t socket = 0;        // which listening socket of its kind it came in on (replies leave from it)
  bool authenticated = false;  // its shared-key tag verified and its nonce fresh (the shell checks both)
};

}  // namespace animera
