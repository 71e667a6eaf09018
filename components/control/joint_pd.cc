#include "components/control/joint_pd.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace skinwbc::control {

JointPd::JointPd(std::vector<double> kp, std::vector<double> kd)
    : kp_(std::move(kp)), kd_(std::move(kd)) {
  if (kp_.empty() || kp_.size() != kd_.size()) {
    throw std::invalid_argument("JointPd: kp and kd must be non-empty and of equal length");
  }
  for (std::size_t j = 0; j < kp_.size(); ++j) {
    if (!(kp_[j] >= 0.0) || !(kd_[j] >= 0.0)) {
      throw std::invalid_argument("JointPd: gains must be finite and >= 0 (joint " +
                                  std::to_string(j) + ")");
    }
  }
}

void JointPd::compute(const double* q_des, const double* qd_des, const double* q,
                      const double* qd, double* tau) const {
  for (std::size_t j = 0; j < kp_.size(); ++j) {
    tau[j] = kp_[j] * (q_des[j] - q[j]) + kd_[j] * (qd_des[j] - qd[j]);  // Calandra eq. (12)
  }
}

TrackingStats::TrackingStats(std::size_t n) : sum_abs_(n, 0.0), sum_sq_(n, 0.0), max_abs_(n, 0.0) {}

void TrackingStats::add(const double* q_des, const double* q) {
  for (std::size_t j = 0; j < size(); ++j) {
    const double e = std::abs(q_des[j] - q[j]);
    sum_abs_[j] += e;
    sum_sq_[j] += e * e;
    max_abs_[j] = std::max(max_abs_[j], e);
  }
  ++samples_;
}

void TrackingStats::reset() {
  std::fill(sum_abs_.begin(), sum_abs_.end(), 0.0);
  std::fill(sum_sq_.begin(), sum_sq_.end(), 0.0);
  std::fill(max_abs_.begin(), max_abs_.end(), 0.0);
  samples_ = 0;
}

double TrackingStats::mean_abs(std::size_t j) const {
  return samples_ == 0 ? 0.0 : sum_abs_[j] / static_cast<double>(samples_);
}

double TrackingStats::rms(std::size_t j) const {
  return samples_ == 0 ? 0.0 : std::sqrt(sum_sq_[j] / static_cast<double>(samples_));
}

bool all_finite(const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

}  // namespace skinwbc::control
