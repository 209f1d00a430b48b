// SPDX-License-Identifier: MIT
#include "protocols/shared_key/shared_key.h"

#include <fcntl.h>
#include <sodium.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "base/little_endian.h"
#include "base/text_reader.h"

namespace animera {
namespace {

static_assert(SharedKey::kKeySize == crypto_aead_xchacha20poly1305_ietf_KEYBYTES);
static_assert(SharedKey::kNonceSize == crypto_aead_xchacha20poly1305_ietf_NPUBBYTES);
static_assert(SharedKey::kMacSize == crypto_aead_xchacha20poly1305_ietf_ABYTES);

void InitSodium() {
  // Safe to call more than once and from several threads; fails only without system randomness.
  if (sodium_init() < 0) std::abort();
}

// This process's nonces: a random sender id drawn once, and a counter.
struct NonceSource {
  uint64_t sender = 0;
  std::atomic<uint64_t> counter{0};
  NonceSource() {
    InitSodium();
    randombytes_buf(&sender, sizeof sender);
  }
};

NonceSource& Nonces() {
  static NonceSource source;  // drawn when a key is made (Parse, Generate), never first on a frame path
  return source;
}

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

Result<SharedKey> SharedKey::Parse(std::string_view text, const std::string& path) {
  TextReader reader(text, path);
  if (!reader.NextLine()) return MakeError(path + ": no key (expected 64 hexadecimal digits)");
  const std::vector<std::string_view>& t = reader.tokens();
  if (t.size() != 1 || t[0].size() != 2 * kKeySize) {
    return reader.Fail("expected one key of 64 hexadecimal digits (make one with `animera keygen FILE`)");
  }
  Nonces();
  SharedKey key;
  for (size_t i = 0; i < kKeySize; ++i) {
    const int high = HexDigit(t[0][2 * i]), low = HexDigit(t[0][2 * i + 1]);
    if (high < 0 || low < 0) return reader.Fail("the key has a character that is not a hexadecimal digit");
    key.key_[i] = static_cast<uint8_t>(high * 16 + low);
  }
  if (reader.NextLine()) return reader.Fail("more than one key in the file");
  return key;
}

Result<SharedKey> SharedKey::Load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(path + ": cannot open the key file: " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  return Parse(text.str(), path);
}

SharedKey SharedKey::Generate() {
  Nonces();
  SharedKey key;
  crypto_aead_xchacha20poly1305_ietf_keygen(key.key_.data());
  return key;
}

std::string SharedKey::FileText() const {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string text = "# AnimeraMera shared key: give the same file to the server (key FILE) and its clients (--key FILE)\n";
  for (uint8_t b : key_) text += {kDigits[b >> 4], kDigits[b & 15]};
  return text + "\n";
}

Status SharedKey::Create(const std::string& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return MakeError(path + ": cannot create the key file: " + std::strerror(errno));
  const std::string text = Generate().FileText();
  const bool written = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  const bool closed = ::close(fd) == 0;
  if (!written || !closed) return MakeError(path + ": cannot write the key file: " + std::strerror(errno));
  return Ok{};
}

uint64_t SharedKey::WallClockNs() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1'000'000'000ull + static_cast<uint64_t>(ts.tv_nsec);
}

SharedKey::Nonce SharedKey::ReadNonce(std::span<const uint8_t, kNonceSize> nonce) {
  return {LoadLe(nonce.data()), LoadLe(nonce.data() + 8), LoadLe(nonce.data() + 16)};
}

SharedKey::Tag SharedKey::TagOf(std::span<const uint8_t> bytes) const {
  NonceSource& source = Nonces();
  std::array<uint8_t, kNonceSize> nonce;
  StoreLe(WallClockNs(), nonce.data());
  StoreLe(source.sender, nonce.data() + 8);
  StoreLe(source.counter.fetch_add(1, std::memory_order_relaxed), nonce.data() + 16);
  return TagOf(bytes, nonce);
}

SharedKey::Tag SharedKey::TagOf(std::span<const uint8_t> bytes, std::span<const uint8_t, kNonceSize> nonce) const {
  Tag tag;
  std::memcpy(tag.data(), nonce.data(), kNonceSize);
  // Nothing encrypted: the datagram is associated data, so the output is the authenticator alone.
  unsigned long long written = 0;
  crypto_aead_xchacha20poly1305_ietf_encrypt(tag.data() + kNonceSize, &written, nullptr, 0, bytes.data(), bytes.size(),
                                             nullptr, nonce.data(), key_.data());
  return tag;
}

std::optional<std::span<const uint8_t>> SharedKey::Verify(std::span<const uint8_t> datagram) const {
  if (datagram.size() < kTagSize) return std::nullopt;
  const std::span<const uint8_t> body = datagram.first(datagram.size() - kTagSize);
  const uint8_t* tag = datagram.data() + body.size();
  // The authenticator is the "ciphertext" of an empty message; libsodium compares it in constant time.
  if (crypto_aead_xchacha20poly1305_ietf_decrypt(nullptr, nullptr, nullptr, tag + kNonceSize, kMacSize, body.data(),
                                                 body.size(), tag, key_.data()) != 0) {
    return std::nullopt;
  }
  return body;
}

std::optional<std::span<uint8_t>> SharedKey::Verify(std::span<uint8_t> datagram) const {
  if (!Verify(std::span<const uint8_t>(datagram))) return std::nullopt;
  return datagram.first(datagram.size() - kTagSize);
}

}  // namespace animera
