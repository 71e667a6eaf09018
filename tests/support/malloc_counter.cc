#include "tests/support/malloc_counter.h"

extern "C" void* __libc_malloc(std::size_t n);

namespace {
thread_local std::size_t t_mallocs = 0;
}

extern "C" void* malloc(std::size_t n) {
  ++t_mallocs;
  return __libc_malloc(n);
}

namespace skinwbc::test {
std::size_t thread_mallocs() { return t_mallocs; }
}  // namespace skinwbc::test
