#include "components/runtime/stats.h"

#include <algorithm>
#include <cmath>

namespace skinwbc::runtime {

DurationHistogram::DurationHistogram(std::uint32_t max_us) : bins_(max_us, 0) {}

void DurationHistogram::record_ns(std::int64_t ns) {
  if (ns < 0) ns = 0;
  const std::uint64_t us = static_cast<std::uint64_t>(ns / 1000);
  if (us < bins_.size()) {
    ++bins_[us];
  } else {
    ++overflow_;
  }
  ++count_;
  sum_ns_ += static_cast<double>(ns);
  max_ns_ = std::max(max_ns_, ns);
}

void DurationHistogram::reset() {
  std::fill(bins_.begin(), bins_.end(), 0);
  overflow_ = 0;
  count_ = 0;
  sum_ns_ = 0.0;
  max_ns_ = 0;
}

double DurationHistogram::mean_us() const {
  return count_ == 0 ? 0.0 : sum_ns_ / static_cast<double>(count_) / 1000.0;
}

double DurationHistogram::max_us() const { return static_cast<double>(max_ns_) / 1000.0; }

double DurationHistogram::percentile_us(double q) const {
  if (count_ == 0) return 0.0;
  q = std::clamp(q, 0.0, 1.0);
  // Rank of the sample holding the quantile, 1-based ("nearest rank").
  const auto rank = std::max<std::uint64_t>(
      1, static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_))));
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    seen += bins_[i];
    if (seen >= rank) return std::min(static_cast<double>(i + 1), max_us());
  }
  return max_us();
}

}  // namespace skinwbc::runtime
