#pragma once
/// @file
/// Fixed-size duration histogram for per-cycle timing statistics.
///
/// Recording is O(1) and never allocates (the bins are allocated once at
/// construction), so it may be used inside the control loop. Resolution is
/// 1 us up to `max_us`; longer durations land in an overflow bin but still
/// count towards the exact maximum and mean.

#include <cstdint>
#include <vector>

namespace skinwbc::runtime {

class DurationHistogram {
 public:
  explicit DurationHistogram(std::uint32_t max_us = 20'000);

  /// Record one duration in nanoseconds (negative values count as zero).
  void record_ns(std::int64_t ns);
  void reset();

  std::uint64_t count() const { return count_; }
  double mean_us() const;
  double max_us() const;
  /// Upper edge of the bin holding quantile `q` in [0, 1], in microseconds;
  /// 0 when empty. Overflowed quantiles report the exact maximum.
  double percentile_us(double q) const;

 private:
  std::vector<std::uint64_t> bins_;  // bins_[i]: durations in [i, i+1) us
  std::uint64_t overflow_ = 0;
  std::uint64_t count_ = 0;
  double sum_ns_ = 0.0;
  std::int64_t max_ns_ = 0;
};

}  // namespace skinwbc::runtime
