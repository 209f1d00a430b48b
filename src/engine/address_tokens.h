// SPDX-License-Identifier: MIT
//
// Address validation without state, after QUIC's retry tokens and DTLS's cookies. A token is a time
// slot and a keyed MAC (SipHash-2-4, libsodium's crypto_shorthash) of that slot and the peer's address
// and port. A peer that echoes a token it was sent at that address and port has shown it receives
// there, so the server may send it more than it sent; until then the server answers it only with a
// Challenge no larger than three times what it received. The key is random per server run: a restart
// makes every token invalid, and clients are challenged again.
//
// A token stays valid for the slot it was issued in and the next one (one to two periods); one from the
// previous slot is still accepted and reported as due for renewal.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "net/endpoint.h"

namespace animera::engine {

class AddressTokens {
 public:
  static constexpr size_t kSize = 16;  // the slot (8 bytes, little-endian), then the MAC (8 bytes)
  using Token = std::array<uint8_t, kSize>;
  enum class Verdict : uint8_t { kValid, kRenew, kInvalid };

  explicit AddressTokens(uint64_t period_ns);  // a fresh random key

  Token Issue(const net::Endpoint& peer, uint64_t now_ns) const;
  // Allocation-free, constant time in the MAC comparison.
  Verdict Check(std::span<const uint8_t> token, const net::Endpoint& peer, uint64_t now_ns) const;

 private:
  void Mac(uint64_t slot, const net::Endpoint& peer, uint8_t out[8]) const;

  uint64_t period_ns_;
  std::array<uint8_t, 16> key_;
};

}  // namespace animera::engine
