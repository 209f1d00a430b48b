// SPDX-License-Identifier: MIT
//
// The sequence lock (base/seqlock.h): what a reader keeps is always one whole write, whether the writer
// overlaps it by construction or by racing it on another thread.
#include <array>
#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "base/seqlock.h"

namespace animera {
namespace {

TEST(Seqlock, ReadsBackWhatWasWritten) {
  Seqlock lock(3);
  uint64_t sequence = 1;
  ASSERT_TRUE(lock.BeginRead(sequence));
  EXPECT_EQ(sequence, 0u);  // nothing written yet
  // Twelve bytes: a partial last word comes back as it went.
  const std::array<float, 3> written = {1.5f, -2.0f, 3.25f};
  for (int i = 0; i < 2; ++i) {
    lock.BeginWrite();
    lock.Store(1, std::as_bytes(std::span(written)));
    lock.EndWrite();
  }
  std::array<float, 3> read{};
  ASSERT_TRUE(lock.BeginRead(sequence));
  lock.Load(1, std::as_writable_bytes(std::span(read)));
  EXPECT_TRUE(lock.EndRead(sequence));
  EXPECT_EQ(read, written);
  EXPECT_EQ(sequence / 2, 2u);  // two writes
}

TEST(Seqlock, AReadThatAWriteOverlapsIsNotKept) {
  Seqlock lock(1);
  uint64_t sequence = 0;
  // A write begun after the read began.
  ASSERT_TRUE(lock.BeginRead(sequence));
  lock.BeginWrite();
  EXPECT_FALSE(lock.EndRead(sequence));
  // A read begun while a write is under way.
  uint64_t during = 0;
  EXPECT_FALSE(lock.BeginRead(during));
  lock.EndWrite();
  // A whole write between the read's beginning and its end.
  ASSERT_TRUE(lock.BeginRead(sequence));
  lock.BeginWrite();
  lock.EndWrite();
  EXPECT_FALSE(lock.EndRead(sequence));
  // No write since: kept.
  ASSERT_TRUE(lock.BeginRead(sequence));
  EXPECT_TRUE(lock.EndRead(sequence));
}

// Write number k stores, in every word i, (k << 16) | i: a copy holding words of two writes, or a word
// in the wrong place, shows it.
constexpr size_t kWords = 256;
uint64_t WordOf(uint64_t write, size_t i) { return write << 16 | i; }

TEST(Seqlock, ReadersRacingTheWriterKeepOnlyWholeWrites) {
  constexpr int kReaders = 2;
  constexpr uint64_t kReadsEach = 20'000;  // whole copies each reader must keep
  Seqlock lock(kWords);
  std::atomic<int> readers_done{0};
  // The count ends the test; the wall clock only stops a starved run (and fails it below).
  const auto cap = std::chrono::steady_clock::now() + std::chrono::seconds(60);

  std::thread writer([&] {
    std::vector<uint64_t> payload(kWords);
    for (uint64_t k = 1; readers_done.load(std::memory_order_relaxed) < kReaders; ++k) {
      for (size_t i = 0; i < kWords; ++i) payload[i] = WordOf(k, i);
      lock.BeginWrite();
      lock.Store(0, std::as_bytes(std::span(payload)));
      lock.EndWrite();
      if (k % 8 == 0) std::this_thread::yield();  // lets readers on a busy machine run between writes
    }
  });

  struct Tally {
    uint64_t kept = 0, retried = 0, torn = 0, backwards = 0;
  };
  std::array<Tally, kReaders> tallies{};
  std::vector<std::thread> readers;
  for (int r = 0; r < kReaders; ++r) {
    readers.emplace_back([&, r] {
      Tally& t = tallies[static_cast<size_t>(r)];
      std::vector<uint64_t> copy(kWords);
      uint64_t last = 0;
      while (t.kept < kReadsEach && std::chrono::steady_clock::now() < cap) {
        uint64_t sequence = 0;
        if (!lock.BeginRead(sequence)) {
          ++t.retried;
          continue;
        }
        lock.Load(0, std::as_writable_bytes(std::span(copy)));
        if (!lock.EndRead(sequence)) {
          ++t.retried;
          continue;
        }
        if (sequence == 0) continue;  // before the first write: all zeros
        ++t.kept;
        const uint64_t k = sequence / 2;  // the write this copy must be
        for (size_t i = 0; i < kWords; ++i) t.torn += copy[i] != WordOf(k, i);
        t.backwards += k < last;
        last = k;
      }
      readers_done.fetch_add(1, std::memory_order_relaxed);
    });
  }
  for (std::thread& t : readers) t.join();
  writer.join();

  for (size_t r = 0; r < tallies.size(); ++r) {
    const Tally& t = tallies[r];
    EXPECT_EQ(t.kept, kReadsEach) << "the readers were starved until the safety cap";
    EXPECT_EQ(t.torn, 0u);
    EXPECT_EQ(t.backwards, 0u);
    ::testing::Test::RecordProperty("reader" + std::to_string(r) + "_retried", std::to_string(t.retried));
  }
}

}  // namespace
}  // namespace animera
