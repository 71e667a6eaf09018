#pragma once
/// @file
/// The humanoid as hardware: HumanoidModel (the Simbody plant) behind the
/// same command discipline as the arm's ArmHardware — size and finiteness
/// checked, torques clamped to the actuators' limits, a watchdog that damps
/// the joints when valid commands stop — plus the pushes of an experiment,
/// scheduled in sim time. Plain C++, no DDS: the sim process wraps it.
///
/// @verbatim
///   submit(τ, n) ──▶ ┌──────────────────────────┐ ──▶ read(): encoders q, q̇ (+ noise),
///                    │ HumanoidHardware         │          joint torque sensors,
///   pushes (config) ─▶│  watchdog, damping,      │          ankle F/T (bias + noise)
///   push(...) ──────▶ │  HumanoidModel (Simbody) │ ──▶ model(): ground truth
///                    └──────────────────────────┘
/// @endverbatim
///
/// Velocity noise: HumanoidModel adds noise to q (encoders) only; q̇ gets
/// N(0, velocity_noise²) here, as the arm's hardware does.
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/arm_hardware.h"  // CommandVerdict
#include "sim/humanoid/humanoid_model.h"

namespace skinwbc::sim {

/// A push of the experiments: `force` (world, N) at `point` (body frame, m)
/// on link `body`, from sim time `start` for `duration` s (impulse =
/// force · duration).
struct ScheduledPush {
  double start = 0.0;
  std::string body = "utorso";
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double duration = 0.1;
};

struct HumanoidHardwareConfig {
  double dt = 0.002;                 ///< s, one control cycle (Yamane: 500 Hz)
  double velocity_noise = 5e-3;      ///< rad/s, std of q̇ noise
  double watchdog_timeout = 0.05;    ///< s of sim time without a valid command
  double damping = 5.0;              ///< N m s/rad, every joint, while the watchdog holds
  std::uint64_t seed = 1;
  std::vector<ScheduledPush> pushes;
};

class HumanoidHardware {
 public:
  using Vector = Eigen::VectorXd;

  /// Builds the plant (HumanoidModel(params)). Throws std::invalid_argument
  /// on a bad config (naming the field), UrdfError from the model, and
  /// std::invalid_argument for a push on an unknown body (naming it).
  HumanoidHardware(const HumanoidParams& params, const HumanoidHardwareConfig& config);

  /// A torque command for the n_joints() joints (joint_names() order).
  /// Wrong size or a non-finite value: refused and counted, the command in
  /// force stays. Otherwise clamped to ±torque_limits() and kept.
  CommandVerdict submit(const double* tau, std::uint32_t n);
  /// One control cycle of dt: the command in force (or −damping · q̇ once
  /// the watchdog has tripped), the pushes whose start falls in it.
  void step();
  void trip_watchdog() { damping_ = true; }
  bool damping() const { return damping_; }

  /// Sensor readings after the last step: encoders (model's noise), q̇ +
  /// velocity noise, joint torque sensors. Sizes n_joints().
  void read(Vector& q, Vector& qd, Vector& tau) ;

  /// An extra push now (from a topic); validated like the scheduled ones.
  void push(const std::string& body, const Eigen::Vector3d& force, const Eigen::Vector3d& point,
            double duration);
  /// Total push force applied over the last step, world, N.
  const Eigen::Vector3d& push_force() const { return push_force_; }

  int n_joints() const { return model_.n_joints(); }
  double time() const { return model_.time(); }
  std::uint64_t steps() const { return steps_; }
  std::uint64_t rejected() const { return rejected_; }
  std::uint64_t clamped() const { return clamped_; }
  const HumanoidModel& model() const { return model_; }
  HumanoidModel& model() { return model_; }
  const HumanoidHardwareConfig& config() const { return config_; }

 private:
  HumanoidModel model_;
  HumanoidHardwareConfig config_;
  Vector command_, applied_;
  std::vector<bool> push_started_;
  std::vector<double> push_end_;  // sim time each push (scheduled, then topic) ends
  std::vector<Eigen::Vector3d> push_forces_;
  Eigen::Vector3d push_force_ = Eigen::Vector3d::Zero();
  bool damping_ = false;
  double since_valid_ = 0.0;
  std::uint64_t steps_ = 0, rejected_ = 0, clamped_ = 0;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace skinwbc::sim
