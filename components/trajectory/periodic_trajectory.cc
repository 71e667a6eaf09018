#include "components/trajectory/periodic_trajectory.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace skinwbc::trajectory {

PeriodicTrajectory::PeriodicTrajectory(PeriodicTrajectoryParams p) : p_(std::move(p)) {
  const std::size_t n = p_.center.size();
  if (n == 0) throw std::invalid_argument("trajectory: 'center' is empty");
  if (p_.amplitude.size() != n || p_.frequency.size() != n || p_.phase.size() != n) {
    throw std::invalid_argument(
        "trajectory: center, amplitude, frequency and phase must have the same length (" +
        std::to_string(n) + ")");
  }
  if (!(p_.ramp_time >= 0.0)) throw std::invalid_argument("trajectory: ramp_time must be >= 0");
}

void PeriodicTrajectory::sample(double t, double* q, double* qd, double* qdd) const {
  // Quintic smoothstep r(s) = 10 s^3 - 15 s^4 + 6 s^5 and its time derivatives.
  double r = 1.0, dr = 0.0, ddr = 0.0;
  if (p_.ramp_time > 0.0 && t < p_.ramp_time) {
    const double T = p_.ramp_time;
    const double s = std::max(t, 0.0) / T;
    r = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    dr = 30.0 * s * s * (1.0 - s) * (1.0 - s) / T;
    ddr = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (T * T);
  }
  for (std::size_t j = 0; j < size(); ++j) {
    const double w = 2.0 * M_PI * p_.frequency[j];
    const double th = w * t + p_.phase[j];
    const double s = std::sin(th) - std::sin(p_.phase[j]);
    const double c = std::cos(th);
    const double a = p_.amplitude[j];
    q[j] = p_.center[j] + a * r * s;
    qd[j] = a * (dr * s + r * w * c);
    qdd[j] = a * (ddr * s + 2.0 * dr * w * c - r * w * w * std::sin(th));
  }
}

}  // namespace skinwbc::trajectory
