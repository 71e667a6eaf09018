#pragma once
/// @file
/// Counts heap allocations made by the current thread, for tests that guard
/// real-time code: wrap the code under test in an AllocationGuard and assert
/// that count() stayed zero. Link tests/support/alloc_counter.cc into the
/// test binary (it replaces the global operator new).

#include <cstddef>

namespace skinwbc::test {

std::size_t thread_allocations();

class AllocationGuard {
 public:
  AllocationGuard() : start_(thread_allocations()) {}
  std::size_t count() const { return thread_allocations() - start_; }

 private:
  std::size_t start_;
};

}  // namespace skinwbc::test
