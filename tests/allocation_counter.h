// SPDX-License-Identifier: MIT
//
// Counts every allocation of a test program linked with animera_test_allocations (it replaces the
// global operator new), so a test can show that a path allocates nothing.
#pragma once

#include <cstdint>

namespace animera::test {

// Allocations by every thread so far.
uint64_t Allocations();
// The calling thread's own count. Another thread may read it through the pointer once this thread is
// quiet (joined, or parked where the test knows it allocates nothing).
const uint64_t* ThisThreadAllocations();

}  // namespace animera::test
