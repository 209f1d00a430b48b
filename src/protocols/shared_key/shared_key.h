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
// Nonces never repeat under one key: each process draws a random 16-byte prefix once and counts the
// other 8 bytes up, so two senders sharing the key collide only if their prefixes do (1 in 2^128).
//
// The tag proves who made a datagram, not when: a recorded datagram replayed later still verifies, and
// the protocol's own sequence numbers, sessions and address tokens are what refuse it.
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

  // The tag of `bytes`, with the next nonce of this process. Allocates nothing, never blocks, thread-safe.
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
