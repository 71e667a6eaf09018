#pragma once
/// @file
/// Monotonic time in nanoseconds: the one clock every skinwbc process stamps
/// samples with. CLOCK_MONOTONIC is shared by all processes of a host, so a
/// stamp written in one process can be compared with `monotonic_ns()` in
/// another to measure latency.

#include <cerrno>
#include <cstdint>
#include <ctime>

namespace skinwbc::runtime {

inline std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

/// Sleeps until `t_ns` on the monotonic_ns() clock (absolute, so a late
/// wake-up does not shift the next deadline); a signal does not cut it short.
inline void sleep_until_ns(std::int64_t t_ns) {
  const timespec ts{static_cast<time_t>(t_ns / 1'000'000'000LL), static_cast<long>(t_ns % 1'000'000'000LL)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace skinwbc::runtime
