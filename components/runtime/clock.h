#pragma once
/// @file
/// Monotonic time in nanoseconds: the one clock every skinwbc process stamps
/// samples with. CLOCK_MONOTONIC is shared by all processes of a host, so a
/// stamp written in one process can be compared with `monotonic_ns()` in
/// another to measure latency.

#include <cstdint>
#include <ctime>

namespace skinwbc::runtime {

inline std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

}  // namespace skinwbc::runtime
