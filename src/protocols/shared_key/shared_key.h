// SPDX-License-Identifier: MIT
//
// A key the server and its clients share, for networks where source addresses can be forged and address
// validation alone is not enough. With a key set, every datagram of the native protocol, in and out, ends
// in a 40-byte tag: a 24-byte nonce, then the 16-byte authenticator XChaCha20-Poly1305 (libsodium's
// crypto_aead_xchacha20poly1305_ietf, IETF draft-irtf-cfrg-xchacha) computes over the datagram's bytes as
// associated data with nothing encrypted. A datagram whose tag does not verify is dropped before any
// decoder reads it. VMC traffic is never tagged: its receivers and performer apps would not know the
// trailer.
//
// A nonce is the send time (CLOCK_REALTIME nanoseconds, 8 bytes little-endian), the sender: a random
// 8-byte id each process draws once, and that process's counter (8 bytes little-endian, counted up). Nonces
// never repeat under one key: within a process the counter does not, and two processes collide only if
// their ids do (1 in 2^64).
//
// The tag proves who made a datagram, not when; the nonce says when, and the server's ReplayGuard
// (replay_guard.h) takes each keyed datagram once and only fresh.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "base/result.h"

namespace animera {

class SharedKey {
 public:
  static constexpr size_t kKeySize = 32;
  static constexpr size_t kNonceSize = 24;
  static constexpr size_t kMacSize = 16;
  static constexpr size_t kTagSize = kNonceSize + kMacSize;  // the nonce, then the authenticator
  using Tag = std::array<uint8_t, kTagSize>;
  // A nonce's three parts.
  struct Nonce {
    uint64_t time_ns = 0;  // CLOCK_REALTIME when the tag was made
    uint64_t sender = 0;   // drawn at random once per process
    uint64_t counter = 0;  // the process's tags so far
  };
  static Nonce ReadNonce(std::span<const uint8_t, kNonceSize> nonce);
  // CLOCK_REALTIME in nanoseconds: the clock of nonces' send times.
  static uint64_t WallClockNs();

  // A key file: 64 hexadecimal digits on one line; blank lines and '#' comments aside. Errors name the
  // file and the line.
  static Result<SharedKey> Parse(std::string_view text, const std::string& path);
  static Result<SharedKey> Load(const std::string& path);
  // A fresh random key (libsodium's randombytes).
  static SharedKey Generate();
  // The key file's text for this key.
  std::string FileText() const;
  // Writes a new key file readable by its owner only; refuses to overwrite one.
  static Status Create(const std::string& path);

  // The tag of `bytes`, with the next nonce of this process, stamped now. Allocates nothing, never
  // blocks, thread-safe.
  Tag TagOf(std::span<const uint8_t> bytes) const;
  // With a given nonce: for known-answer tests. Never reuse a nonce for other bytes.
  Tag TagOf(std::span<const uint8_t> bytes, std::span<const uint8_t, kNonceSize> nonce) const;
  // The datagram without its tag when the tag is good; nothing otherwise (too short, or a tag made with
  // another key or over other bytes). Compared in constant time.
  std::optional<std::span<uint8_t>> Verify(std::span<uint8_t> datagram) const;
  std::optional<std::span<const uint8_t>> Verify(std::span<const uint8_t> datagram) const;

  bool operator==(const SharedKey&) const = default;

 private:
  std::array<uint8_t, kKeySize> key_{};
};

}  // namespace animera
