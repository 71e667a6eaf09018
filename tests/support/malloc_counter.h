#pragma once
/// @file
/// Counts malloc() calls made by the current thread. Eigen allocates with
/// malloc, not operator new, so AllocationGuard (alloc_counter.h) does not
/// see its temporaries; tests of Eigen code read this counter too. The
/// definition (malloc_counter.cc, library skinwbc_malloc_counter) interposes the
/// public malloc symbol over glibc's __libc_malloc; link the library
/// skinwbc_malloc_counter into the test binaries that use it, only.
#include <cstddef>

namespace skinwbc::test {
std::size_t thread_mallocs();
}  // namespace skinwbc::test
