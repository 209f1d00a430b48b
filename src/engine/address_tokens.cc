// SPDX-License-Identifier: MIT
#include "engine/address_tokens.h"

#include <sodium.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include "base/little_endian.h"

namespace animera::engine {
namespace {

static_assert(crypto_shorthash_BYTES == 8 && crypto_shorthash_KEYBYTES == 16);

}  // namespace

AddressTokens::AddressTokens(uint64_t period_ns) : period_ns_(std::max<uint64_t>(period_ns, 1)) {
  // sodium_init is safe to call more than once and from several threads; it fails only when the
  // system has no randomness to offer, and a server without a secret key must not start.
  if (sodium_init() < 0) std::abort();
  crypto_shorthash_keygen(key_.data());
}

void AddressTokens::Mac(uint64_t slot, const net::Endpoint& peer, uint8_t out[8]) const {
  // slot, family, port, address: at most 8 + 1 + 2 + 16 bytes.
  uint8_t message[27];
  StoreLe(slot, message);
  const std::span<const uint8_t> host = peer.host_bytes();
  message[8] = static_cast<uint8_t>(host.size());
  message[9] = static_cast<uint8_t>(peer.port() >> 8);
  message[10] = static_cast<uint8_t>(peer.port());
  std::memcpy(message + 11, host.data(), host.size());
  crypto_shorthash(out, message, 11 + host.size(), key_.data());
}

AddressTokens::Token AddressTokens::Issue(const net::Endpoint& peer, uint64_t now_ns) const {
  Token token{};
  const uint64_t slot = now_ns / period_ns_;
  StoreLe(slot, token.data());
  Mac(slot, peer, token.data() + 8);
  return token;
}

AddressTokens::Verdict AddressTokens::Check(std::span<const uint8_t> token, const net::Endpoint& peer, uint64_t now_ns) const {
  if (token.size() != kSize) return Verdict::kInvalid;
  const uint64_t slot = LoadLe(token.data()), now = now_ns / period_ns_;
  if (slot != now && slot + 1 != now) return Verdict::kInvalid;
  uint8_t expected[8];
  Mac(slot, peer, expected);
  if (sodium_memcmp(expected, token.data() + 8, sizeof expected) != 0) return Verdict::kInvalid;
  return slot == now ? Verdict::kValid : Verdict::kRenew;
}

}  // namespace animera::engine
