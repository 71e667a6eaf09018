#pragma once
/// @file
/// Smooth periodic joint reference, like the papers' tracking task.
///
///   q_des(t) = c + a ⊙ r(t) ⊙ (sin(ω t + φ) − sin φ)
///
/// with per-joint centre c, amplitude a, angular frequency ω = 2π f and phase
/// φ, and a quintic ramp r(t) from 0 to 1 over `ramp_time` so the reference
/// starts at rest at c (where the robot stands) with continuous position,
/// velocity and acceleration. Velocity and acceleration are the exact
/// derivatives, so a feed-forward ID term sees a consistent q̈_des.

#include <cstddef>
#include <vector>

namespace skinwbc::trajectory {

struct PeriodicTrajectoryParams {
  std::vector<double> center;     // rad
  std::vector<double> amplitude;  // rad
  std::vector<double> frequency;  // Hz
  std::vector<double> phase;      // rad
  double ramp_time = 1.0;         // s; 0 starts at full amplitude
};

class PeriodicTrajectory {
 public:
  /// Throws std::invalid_argument if the vectors differ in length or are empty.
  explicit PeriodicTrajectory(PeriodicTrajectoryParams p);

  std::size_t size() const { return p_.center.size(); }
  /// Fill q, qd, qdd (each of size()) at time t. No allocation.
  void sample(double t, double* q, double* qd, double* qdd) const;

 private:
  PeriodicTrajectoryParams p_;
};

}  // namespace skinwbc::trajectory
