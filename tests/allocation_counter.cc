// SPDX-License-Identifier: MIT
#include "allocation_counter.h"

#include <execinfo.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>

namespace {
std::atomic<uint64_t> g_allocations{0};
thread_local uint64_t t_allocations = 0;

constexpr int kMaxStacks = 8, kDepth = 32;
void* g_stacks[kMaxStacks][kDepth];
int g_depths[kMaxStacks];
std::atomic<int> g_recorded{0};
thread_local std::atomic<bool> t_records{false};
thread_local bool t_recording = false;  // inside backtrace(), which must not record itself
// backtrace() loads libgcc's unwinder, allocating, on its first call: made here, before any test runs.
[[maybe_unused]] const int g_unwinder_loaded = [] {
  void* frame[1];
  return backtrace(frame, 1);
}();

void Count() {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  ++t_allocations;
  if (t_records.load(std::memory_order_relaxed) && !t_recording) {
    t_recording = true;
    const int slot = g_recorded.fetch_add(1);
    if (slot < kMaxStacks) g_depths[slot] = backtrace(g_stacks[slot], kDepth);
    t_recording = false;
  }
}
}  // namespace

namespace animera::test {
uint64_t Allocations() { return g_allocations.load(); }
const uint64_t* ThisThreadAllocations() { return &t_allocations; }
std::atomic<bool>* ThisThreadRecordsStacks() { return &t_records; }
void ClearRecordedStacks() { g_recorded = 0; }
int RecordedStacks() { return g_recorded.load(); }
void PrintRecordedStacks() {
  const int recorded = g_recorded.load();
  for (int i = 0; i < recorded && i < kMaxStacks; ++i) {
    std::fprintf(stderr, "allocation %d of %d recorded:\n", i + 1, recorded);
    backtrace_symbols_fd(g_stacks[i], g_depths[i], 2);
  }
}
}  // namespace animera::test

// Not inlined: GCC would otherwise see free() meet operator new and warn of a mismatch.
[[gnu::noinline]] void* operator new(std::size_t size) {
  Count();
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void* operator new[](std::size_t size) { return operator new(size); }
[[gnu::noinline]] void* operator new(std::size_t size, std::align_val_t align) {
  Count();
  const std::size_t a = static_cast<std::size_t>(align);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void* operator new[](std::size_t size, std::align_val_t align) { return operator new(size, align); }
// The nothrow forms too (simdjson's parser allocates with them): every form must meet the same free().
[[gnu::noinline]] void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  Count();
  return std::malloc(size ? size : 1);
}
[[gnu::noinline]] void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept { return operator new(size, tag); }
[[gnu::noinline]] void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
