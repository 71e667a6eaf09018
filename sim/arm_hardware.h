#pragma once
/// @file
/// The arm's "hardware": what a motor-control board and its sensors do around
/// the rigid-body model, with no DDS in it.
///
/// Inputs:  torque command (per joint, N m), one per control cycle
/// Outputs: encoder reading q, q̇ (with Gaussian noise) and joint torque
///          sensing τ (with noise), at the cycle's sim time
///
/// A command is validated before it can reach the model: wrong joint count or
/// any NaN/Inf rejects the whole command (counted; the last valid command is
/// held for that step), values beyond ±tau_max are clamped (counted). A
/// watchdog trips when no valid command was accepted for `watchdog_timeout`
/// seconds of sim time — or when the node says the wall-clock wait for one
/// ran out — and replaces the command with joint damping τ = −D q̇ until a
/// valid command is accepted again. Noise comes from one seeded generator,
/// so a run is a deterministic function of its commands and the seed.

#include <array>
#include <cstdint>
#include <random>

#include <vector>

#include "sim/arm_model.h"
#include "sim/arm_params.h"
#include "sim/obstacle.h"

namespace skinwbc::sim {

struct HardwareConfig {
  double dt = 0.001;                                 // s, one control cycle
  double encoder_noise = 2e-4;                       // rad, std of q noise
  double velocity_noise = 5e-3;                      // rad/s, std of q̇ noise
  double torque_noise = 0.02;                        // N m, std of τ noise
  std::uint64_t seed = 1;
  double watchdog_timeout = 0.05;                    // s
  std::array<double, kArmDof> damping{2.0, 2.0, 1.0, 1.0};  // N m s/rad in watchdog
};

enum class CommandVerdict { kAccepted, kClamped, kRejectedSize, kRejectedNonFinite };

struct SensorReading {
  std::array<double, kArmDof> q{};
  std::array<double, kArmDof> qd{};
  std::array<double, kArmDof> tau{};
};

class ArmHardware {
 public:
  /// Throws std::invalid_argument on a bad config (non-positive dt, negative
  /// noise or damping, non-positive watchdog timeout).
  ArmHardware(const ArmParams& params, const HardwareConfig& config,
              const std::vector<ObstacleParams>& obstacles = {});

  /// Validate `n` torques and make them the command for the next step().
  CommandVerdict submit(const double* tau, std::uint32_t n);
  /// Advance one cycle (dt) with the current command, or damping if the
  /// watchdog has tripped.
  void step();
  /// The node's wall-clock watchdog: no command came in time.
  void trip_watchdog() { damping_ = true; }

  /// Noisy sensor reading of the current state (draws noise: call once per cycle).
  void read(SensorReading& out);

  bool damping() const { return damping_; }
  double time() const { return scene_.arm().time(); }
  std::uint64_t steps() const { return steps_; }
  std::uint64_t rejected() const { return rejected_; }
  std::uint64_t clamped() const { return clamped_; }
  const std::array<double, kArmDof>& applied_torque() const { return applied_; }
  const ArmModel& model() const { return scene_.arm(); }
  ArmModel& model() { return scene_.arm(); }
  /// The arm with its table and obstacles: what sensor models sample.
  const ArmScene& scene() const { return scene_; }
  const HardwareConfig& config() const { return config_; }

 private:
  ArmScene scene_;
  HardwareConfig config_;
  std::array<double, kArmDof> tau_max_{};
  std::array<double, kArmDof> command_{};
  std::array<double, kArmDof> applied_{};
  bool damping_ = false;
  double since_valid_ = 0.0;  // sim time since the last accepted command
  std::uint64_t steps_ = 0;
  std::uint64_t rejected_ = 0;
  std::uint64_t clamped_ = 0;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace skinwbc::sim
