// SPDX-License-Identifier: MIT
//
// A sequence lock: one writer publishes a payload of words that it never waits to overwrite, and any
// number of readers copy it out, beginning again when a write overlapped their copy.
//
// Orderings (H.-J. Boehm, "Can seqlocks get along with programming language memory models?", 2012):
//   writer  sequence = s + 1 (relaxed); release fence; payload stores (relaxed); sequence = s + 2 (release)
//   reader  s = sequence (acquire); payload loads (relaxed); acquire fence; sequence again (relaxed) == s
// The payload is std::atomic words, so a copy racing a write is well defined (and clean under the
// sanitizers) however it tears; the sequence decides whether it is kept. The release fence keeps every
// payload store after the odd sequence, so a reader that loaded any word of a newer write and then
// passes the acquire fence sees that odd sequence (or a later one) and begins again. The release store
// of the even sequence keeps every payload store before it, so a reader that acquired an even sequence
// copies at least that write. On x86 all of this is plain moves; only the compiler is held back.
//
// The lock never allocates or fails once constructed; the writer never waits; a reader's copy costs a
// load per word and two of the sequence.
#pragma once

#include <algorithm>
#include <atomic>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <span>

namespace animera {

class Seqlock {
 public:
  static constexpr size_t kWordBytes = sizeof(uint64_t);

  // A payload of `words` 64-bit words, all zero.
  explicit Seqlock(size_t words) : words_count_(words), words_(std::make_unique<std::atomic<uint64_t>[]>(words)) {
    for (size_t i = 0; i < words; ++i) words_[i].store(0, std::memory_order_relaxed);
  }
  Seqlock(const Seqlock&) = delete;
  Seqlock& operator=(const Seqlock&) = delete;

  size_t words() const { return words_count_; }
  // Words that hold `bytes` bytes.
  static constexpr size_t WordsFor(size_t bytes) { return (bytes + kWordBytes - 1) / kWordBytes; }

  // --- The writer: one thread at a time, BeginWrite, any Stores, EndWrite.
  void BeginWrite() noexcept {
    const uint64_t s = sequence_.load(std::memory_order_relaxed);
    sequence_.store(s + 1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
  }
  // `bytes` into the payload from word `word` on (a last partial word is padded with zeros). The
  // words must be within words().
  void Store(size_t word, std::span<const std::byte> bytes) noexcept {
    assert(word + WordsFor(bytes.size()) <= words_count_);
    for (size_t i = 0; i * kWordBytes < bytes.size(); ++i) {
      uint64_t w = 0;
      std::memcpy(&w, bytes.data() + i * kWordBytes, std::min(kWordBytes, bytes.size() - i * kWordBytes));
      words_[word + i].store(w, std::memory_order_relaxed);
    }
  }
  void EndWrite() noexcept { sequence_.store(sequence_.load(std::memory_order_relaxed) + 1, std::memory_order_release); }

  // --- Readers, any number on any threads: BeginRead, any Loads, EndRead; when EndRead says no, the
  // copy is torn and is begun again (or given up).
  //
  // False while a write is under way. Otherwise `sequence` is what EndRead checks against, and
  // sequence / 2 the number of writes the copy will show (0: nothing was written yet).
  bool BeginRead(uint64_t& sequence) const noexcept {
    sequence = sequence_.load(std::memory_order_acquire);
    return (sequence & 1) == 0;
  }
  // `bytes.size()` bytes of the payload from word `word` on, whole or torn: only EndRead can tell.
  void Load(size_t word, std::span<std::byte> bytes) const noexcept {
    assert(word + WordsFor(bytes.size()) <= words_count_);
    for (size_t i = 0; i * kWordBytes < bytes.size(); ++i) {
      const uint64_t w = words_[word + i].load(std::memory_order_relaxed);
      std::memcpy(bytes.data() + i * kWordBytes, &w, std::min(kWordBytes, bytes.size() - i * kWordBytes));
    }
  }
  // True when no write began since BeginRead returned `sequence`: every Load since then copied that one
  // write whole. May also be asked midway, before trusting a loaded word (a length) to size the rest.
  bool EndRead(uint64_t sequence) const noexcept {
    std::atomic_thread_fence(std::memory_order_acquire);
    return sequence_.load(std::memory_order_relaxed) == sequence;
  }

 private:
  alignas(64) std::atomic<uint64_t> sequence_{0};  // odd while a write is under way
  size_t words_count_;
  std::unique_ptr<std::atomic<uint64_t>[]> words_;
};

}  // namespace animera
