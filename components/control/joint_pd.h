#pragma once
/// @file
/// Joint-space PD feedback and tracking-error statistics.
///
///   τ_PD = K_P (q_des − q) + K_D (q̇_des − q̇)          Calandra eq. (12)
///
/// The fixed-base whole-body optimizer sums τ_PD with τ_ID (issue: ID model)
/// and τ_CM (Calandra eq. (13)); here it is the PD term alone. Everything
/// works on caller-owned arrays and never allocates.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace skinwbc::control {

class JointPd {
 public:
  /// Throws std::invalid_argument on length mismatch or negative gains.
  JointPd(std::vector<double> kp, std::vector<double> kd);
  std::size_t size() const { return kp_.size(); }
  void compute(const double* q_des, const double* qd_des, const double* q, const double* qd,
               double* tau) const;

 private:
  std::vector<double> kp_, kd_;
};

/// Running mean |e|, RMS and max |e| of e = q_des − q per joint.
class TrackingStats {
 public:
  explicit TrackingStats(std::size_t n);
  void add(const double* q_des, const double* q);
  void reset();
  std::size_t size() const { return sum_abs_.size(); }
  std::uint64_t samples() const { return samples_; }
  double mean_abs(std::size_t j) const;
  double rms(std::size_t j) const;
  double max_abs(std::size_t j) const { return max_abs_[j]; }

 private:
  std::vector<double> sum_abs_, sum_sq_, max_abs_;
  std::uint64_t samples_ = 0;
};

/// True when all n values are finite.
bool all_finite(const double* v, std::size_t n);

}  // namespace skinwbc::control
