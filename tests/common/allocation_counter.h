// Counts every heap allocation of the test binary that links allocation_counter.cc: on glibc the
// executable's malloc family interposes the C library's, so Eigen (malloc), the standard library
// (operator new → malloc) and the C libraries (KDL, SUNDIALS, Bullet) are all counted.
#pragma once

namespace softmpc::testing {

/// Allocations (malloc, calloc, realloc, aligned_alloc) since the program started.
long AllocationCount();

}  // namespace softmpc::testing
