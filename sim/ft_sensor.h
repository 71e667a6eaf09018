#pragma once
/// @file
/// The 6-axis force/torque sensor proximal in the upper arm (iCub's arm F/T
/// sensor; Calandra et al., Sec. IV: "four 6-axis force/torque sensors
/// placed proximally in the middle of legs and arms").
///
/// @verbatim
///                  ┌─────────────────────────────┐
///   ArmScene ────▶ │          FtSensor           │ ──▶ w = (f, m) in S  (N, N m)
///   (state, q̈,     │  cut in link 2, Newton–Euler │
///    contacts)     │  of the distal bodies        │
///                  └─────────────────────────────┘
/// @endverbatim
///
/// Input: the scene's current state (read at call time). Output: the wrench
/// the distal part (upper arm below the cut + forearm + hand, and whatever
/// contacts act on them) exerts on the proximal part, about the sensor
/// origin S, in sensor axes:
///
///   f_S = R_GS^T Σ_b (F_app,b − m_b a_b)
///   m_S = R_GS^T Σ_b (M_app,b + (p_b − p_S) × F_app,b
///                     − [I_b α_b + ω_b × I_b ω_b + (c_b − p_S) × m_b a_b])
///
/// over the distal bodies b ∈ {link 2, link 3}, where (M_app,b, F_app,b) is
/// the applied spatial force on body b about its origin p_b (gravity and
/// contact, exactly as Simbody applies them: getRigidBodyForces at
/// Stage::Dynamics), a_b the COM acceleration, c_b the COM, I_b the central
/// inertia in world axes, ω_b, α_b the angular velocity and acceleration.
/// Joint torques at the elbow are internal to the distal part; the shoulder-
/// yaw torque (motor, friction, stop) acts on the proximal side of the cut
/// and so reaches the sensor through the structure — both are implied by
/// Newton–Euler without being named. Why Newton–Euler and not
/// findMobilizerReactionOnBodyAtMInGround: the mobilizer reaction at joint
/// 2 excludes the joint-axis mobility forces and sits at the joint, not at
/// the sensor; Newton–Euler gives the cut wrench directly.
///
/// ASSUMPTION: the whole of link 2's mass lies distal to the cut (the sensor
/// sits at the top of the upper arm, 2.2 cm below the shoulder-yaw frame
/// origin; the stub above it is not split out of iDyn's link 2).
///
/// Reading = true wrench + bias + N(0, noise_std²) per axis, from a seeded
/// std::mt19937_64: the same seed and the same states give the same readings.

#include <array>
#include <cstdint>
#include <random>

#include "sim/obstacle.h"

namespace SimTK {
class MobilizedBody;
class MultibodySystem;
class State;
}  // namespace SimTK

namespace skinwbc::sim {

/// (fx, fy, fz, mx, my, mz) in sensor axes, N and N m.
using Wrench = std::array<double, 6>;

struct FtSensorConfig {
  /// Sensor origin in link 2's (upper arm, DH frame 2) frame, m. The upper
  /// arm runs along +y of frame 2 from the elbow (origin) to the shoulder-
  /// yaw frame origin at (−0.015, 0.152, 0); the default is 2.2 cm below it.
  /// Sensor axes = frame-2 axes.
  Vec3 position_in_upper_arm{-0.015, 0.13, 0.0};
  Wrench bias{0, 0, 0, 0, 0, 0};       ///< added to every reading
  Wrench noise_std{0, 0, 0, 0, 0, 0};  ///< per axis, >= 0
  std::uint64_t seed = 1;
};

/// Typical iCub arm F/T figures (ASSUMPTION, order of magnitude of the
/// uncalibrated iCub sensor): bias of a few N / 0.1 N m, noise 0.1 N and
/// 0.005 N m.
FtSensorConfig icub_ft_sensor_config();

/// The reading model shared by the arm's and the humanoid's F/T sensors:
/// reading = truth + bias + N(0, noise_std²) per axis, in axis order, from
/// a std::mt19937_64 seeded with config.seed (an axis with noise_std = 0
/// draws nothing). Throws std::invalid_argument on non-finite bias or
/// negative/non-finite noise. apply() allocates nothing.
class FtNoiseModel {
 public:
  explicit FtNoiseModel(const FtSensorConfig& config);
  Wrench apply(const Wrench& truth);

 private:
  Wrench bias_{};
  Wrench noise_std_{};
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

/// The Newton–Euler cut wrench of the equations above, shared with the
/// humanoid (sim/humanoid/humanoid_model.h): the wrench the distal bodies
/// (distal[0..n_distal), each with its inertia, its applied forces and its
/// acceleration in s) exert on the rest, about the point
/// position_in_sensor_body of sensor_body, in sensor_body's axes. s must be
/// realized to Stage::Acceleration. No allocation.
Wrench cut_wrench(const SimTK::MultibodySystem& system, const SimTK::State& s,
                  const SimTK::MobilizedBody* const* distal, int n_distal,
                  const SimTK::MobilizedBody& sensor_body, const Vec3& position_in_sensor_body);

class FtSensor {
 public:
  /// Keeps a reference to scene (it must outlive the sensor). Throws
  /// std::invalid_argument on non-finite fields or negative noise.
  FtSensor(const ArmScene& scene, const FtSensorConfig& config);

  const FtSensorConfig& config() const { return config_; }
  /// Σ of link 2 and link 3 masses (rotors are massless), kg.
  double distal_mass() const { return distal_mass_; }

  /// The exact cut wrench at the scene's current state (no bias, no noise).
  /// Realizes the state to Stage::Acceleration. No allocation.
  Wrench true_wrench() const;
  /// true_wrench() + bias + noise; draws 6 normals. No allocation.
  Wrench read();

 private:
  const ArmScene& scene_;
  FtSensorConfig config_;
  double distal_mass_ = 0;
  FtNoiseModel noise_;
};

}  // namespace skinwbc::sim
