// SPDX-License-Identifier: MIT
//
// A lock-free ring of byte records from one producer thread to one consumer thread. The producer copies
// a record in or, when the ring is full or the record too large, refuses it: it never waits. The
// consumer reads the records in order and may sleep until one comes.
//
// Orderings: the producer writes a record's bytes, then publishes it with a release store of `head_`;
// the consumer acquires `head_` before reading the bytes, and releases `tail_` once done with them, which
// the producer acquires before writing over them. Sleeping is Dekker's handshake on two sequentially
// consistent accesses each side: the consumer stores `sleeping_` then loads `head_`, the producer stores
// `head_` then loads `sleeping_`, so at least one sees the other and a record is never left unseen by a
// sleeping consumer. A wake is a futex call that never blocks, made only when the consumer sleeps.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

namespace animera {

class SpscRing {
 public:
  // `records` entries of at most `record_bytes` each, allocated once here.
  SpscRing(size_t records, size_t record_bytes)
      : count_(records), record_bytes_(record_bytes), storage_(records * record_bytes), sizes_(records) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  size_t record_bytes() const { return record_bytes_; }
  size_t capacity() const { return count_; }

  // Producer: copies `record` in; false when the ring is full or the record larger than record_bytes().
  bool TryPush(std::span<const uint8_t> record) {
    const uint64_t head = head_.load(std::memory_order_relaxed);
    if (record.size() > record_bytes_ || head - tail_.load(std::memory_order_acquire) >= count_) return false;
    const size_t at = static_cast<size_t>(head % count_);
    if (!record.empty()) std::memcpy(storage_.data() + at * record_bytes_, record.data(), record.size());
    sizes_[at] = record.size();
    head_.store(head + 1, std::memory_order_seq_cst);
    if (sleeping_.load(std::memory_order_seq_cst)) Signal();
    return true;
  }

  // Consumer: the oldest record, valid until Pop; empty when there is none.
  std::span<const uint8_t> Front() const {
    const uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (head_.load(std::memory_order_acquire) == tail) return {};
    const size_t at = static_cast<size_t>(tail % count_);
    return {storage_.data() + at * record_bytes_, sizes_[at]};
  }
  bool empty() const { return head_.load(std::memory_order_acquire) == tail_.load(std::memory_order_relaxed); }
  // Consumer: done with the oldest record.
  void Pop() { tail_.store(tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release); }

  // Consumer: sleeps until a record is pushed or Wake is called; returns at once when one is there.
  void Wait() {
    const uint32_t signal = signal_.load(std::memory_order_acquire);
    sleeping_.store(true, std::memory_order_seq_cst);
    if (head_.load(std::memory_order_seq_cst) == tail_.load(std::memory_order_relaxed)) signal_.wait(signal, std::memory_order_acquire);
    sleeping_.store(false, std::memory_order_relaxed);
  }
  // Any thread: ends the consumer's Wait (to stop it).
  void Wake() { Signal(); }

 private:
  void Signal() {
    signal_.fetch_add(1, std::memory_order_release);
    signal_.notify_one();
  }

  const size_t count_;
  const size_t record_bytes_;
  std::vector<uint8_t> storage_;
  std::vector<size_t> sizes_;
  alignas(64) std::atomic<uint64_t> head_{0};  // records pushed
  alignas(64) std::atomic<uint64_t> tail_{0};  // records popped
  alignas(64) std::atomic<bool> sleeping_{false};
  std::atomic<uint32_t> signal_{0};
};

}  // namespace animera
