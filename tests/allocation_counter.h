// SPDX-License-Identifier: MIT
//
// Counts every allocation of a test program linked with animera_test_allocations (it replaces the
// global operator new), so a test can show that a path allocates nothing.
#pragma once

#include <atomic>
#include <cstdint>

namespace animera::test {

// Allocations by every thread so far.
uint64_t Allocations();
// The calling thread's own count. Another thread may read it through the pointer once this thread is
// quiet (joined, or parked where the test knows it allocates nothing).
const uint64_t* ThisThreadAllocations();

// The calling thread's switch for recording the call stack of each of its allocations (the first 8
// recorded since ClearRecordedStacks), set through the pointer by any thread: a test that expects no
// allocation can say, when one happens, where it came from.
std::atomic<bool>* ThisThreadRecordsStacks();
void ClearRecordedStacks();
int RecordedStacks();  // how many were recorded since ClearRecordedStacks (beyond 8, counted only)
// The stacks recorded, to stderr (addresses and, in a program linked with -rdynamic, function names).
void PrintRecordedStacks();

}  // namespace animera::test
