#pragma once
/// @file
/// Simbody model of a 4-DoF iCub-like arm (shoulder pitch, roll, yaw,
/// elbow) bolted to a fixed torso. It is the "robot" of the sim process; it
/// knows nothing about DDS.
///
/// @verbatim
///                 ┌───────────────────────────────┐
///   tau (N m) ──▶ │            ArmModel           │ ──▶ q   (rad)
///                 │  4 revolute joints, gravity,  │ ──▶ qd  (rad/s)
///                 │  viscous friction, end stops  │ ──▶ tau_J (N m)
///                 └───────────────────────────────┘
/// @endverbatim
///
/// Input: the joint (motor) torque tau, held constant over each step();
/// the caller has already clamped it to ±tau_max. Outputs: the true,
/// noise-free joint angles q and rates qd, and the joint torque tau_J the
/// transmission carries, tau_J = tau − b qd (what a joint torque sensor
/// would read; the end-stop reaction is not included).
///
/// Dynamics: M(q) qdd + C(q, qd) qd + g(q) = tau − b qd + tau_stop(q, qd),
/// where tau_stop is a compliant end stop (Simbody MobilityLinearStop) that
/// is zero inside [q_min, q_max]. gravity_torque() and inverse_dynamics()
/// evaluate the rigid-body terms only (no friction, no stops) from the same
/// Simbody model, so a controller using them sees exactly the plant's rigid-
/// body dynamics.
///
/// World frame = iCub root frame (x backwards, y to the right, z up); link
/// frames are iCub's DH frames, so q is the iCub joint angle. Parameters and
/// their sources: sim/arm_params.h, docs/ICUB_ARM.md.
///
/// Not thread-safe: even the const queries use an internal scratch state.

#include <array>
#include <memory>

#include "sim/arm_params.h"

namespace SimTK {
class MultibodySystem;
class SimbodyMatterSubsystem;
class GeneralForceSubsystem;
class MobilizedBody;
class State;
}  // namespace SimTK

namespace skinwbc::sim {

/// Numerical settings of the plant simulation (not robot properties).
struct ArmSimOptions {
  /// Largest internal integration step, s. step(dt) takes
  /// ceil(dt / max_step) equal fixed RK3 steps. 1 ms keeps the stiffest mode
  /// (an end stop hit at the shoulder gimbal posture, <= 9e2 rad/s) inside
  /// RK3's stability region with margin; see the integrator comment in
  /// arm_model.cc. Lower it if you stiffen the stops or drop rotor_inertia.
  double max_step = 1e-3;
};

class ArmModel {
 public:
  using Vec = std::array<double, kArmDof>;

  /// Builds the Simbody system, realizes its topology and sets q = params.q0,
  /// qd = 0, tau = 0, t = 0. Throws std::invalid_argument (see validate())
  /// on bad parameters or options.
  explicit ArmModel(const ArmParams& params, const ArmSimOptions& options = {});
  ~ArmModel();
  ArmModel(ArmModel&&) noexcept;
  ArmModel& operator=(ArmModel&&) noexcept;
  ArmModel(const ArmModel&) = delete;
  ArmModel& operator=(const ArmModel&) = delete;

  int dof() const { return kArmDof; }
  const ArmParams& params() const;
  const ArmSimOptions& options() const;

  /// Puts the arm at (q0, qd0), sets time back to 0 and the applied torque
  /// to zero. Throws std::invalid_argument if a value is not finite or q0 is
  /// outside [q_min, q_max].
  void reset(const Vec& q0, const Vec& qd0);

  /// Joint torque applied during the following step(s), N m. Not clamped
  /// here (the caller owns the tau_max policy); must be finite.
  void set_torque(const Vec& tau);
  const Vec& torque() const;

  /// Advances exactly dt seconds (dt > 0) holding the set torque, with
  /// fixed steps: the same inputs give bitwise the same outputs.
  void step(double dt);

  double time() const;
  Vec position() const;      ///< q, rad
  Vec velocity() const;      ///< qd, rad/s
  Vec acceleration() const;  ///< qdd at the current state and torque, rad/s^2
  /// tau − b qd at the current state, N m.
  Vec joint_torque() const;

  /// Kinetic energy, J.
  double kinetic_energy() const;
  /// Gravitational plus end-stop elastic potential energy, J (gravity zero
  /// at the world origin).
  double potential_energy() const;

  /// g(q): the joint torque that holds the arm still at q, N m.
  Vec gravity_torque(const Vec& q) const;
  /// M(q) qdd + C(q, qd) qd + g(q), N m; no friction, no end stops.
  Vec inverse_dynamics(const Vec& q, const Vec& qd, const Vec& qdd) const;
  /// Joint-space mass matrix M(q), row-major, kg m^2.
  std::array<double, kArmDof * kArmDof> mass_matrix(const Vec& q) const;

  /// @name Seams for sensor models and contact bodies (next issues)
  /// Body frames are the iCub DH frames: link(i) is moved by joint i
  /// (link(2) = upper arm, link(3) = forearm + hand, palm at
  /// params().hand_in_forearm). To add force elements or contact geometry,
  /// use upd_system()/upd_forces()/upd_matter() and then call
  /// finalize_topology(), which re-realizes the topology and carries q, qd,
  /// time and torque over to the new state. The current state (realized to
  /// at least Stage::Velocity) is state().
  /// @{
  const SimTK::MultibodySystem& system() const;
  SimTK::MultibodySystem& upd_system();
  const SimTK::SimbodyMatterSubsystem& matter() const;
  SimTK::SimbodyMatterSubsystem& upd_matter();
  const SimTK::GeneralForceSubsystem& forces() const;
  SimTK::GeneralForceSubsystem& upd_forces();
  const SimTK::MobilizedBody& link(int i) const;
  const SimTK::MobilizedBody& upper_arm() const { return link(2); }
  const SimTK::MobilizedBody& forearm() const { return link(3); }
  const SimTK::State& state() const;
  void finalize_topology();
  /// @}

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skinwbc::sim
