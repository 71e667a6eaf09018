#pragma once
/// @file
/// Allocation-free rigid-body inverse dynamics of the 4-DoF arm: the
/// recursive Newton–Euler algorithm (RNEA, Featherstone & Orin, Springer
/// Handbook of Robotics ch. 2 — Calandra's ref. [17]) over the serial chain
/// that sim::ArmModel builds in Simbody from the same sim::ArmParams.
///
/// @verbatim
///                   ┌──────────────────────────────┐
///   q   (rad)   ──▶ │            ArmRnea           │
///   q̇   (rad/s) ──▶ │  4 links + rotors, gravity   │ ──▶ τ_ID (N m)
///   q̈   (rad/s²)──▶ │  (no friction, no end stops) │
///                   └──────────────────────────────┘
/// @endverbatim
///
///   τ_ID = M(q) q̈ + C(q, q̇) q̇ + g(q)          the τ_RBD of Calandra eq. (1),
///                                              the τ_ID of Calandra eq. (12)
///
/// Terms included — exactly those of ArmModel::inverse_dynamics() (Simbody's
/// calcResidualForceIgnoringConstraints with gravity as the only applied
/// force), so the two agree to rounding:
///   - the four links' masses, COMs and central inertias (link 3 is the
///     forearm with the elbow link, wrist and hand lumped in, as in
///     icub_left_arm()); the palm frame hand_in_forearm carries no mass;
///   - each joint's rotor inertia as a massless disk coaxial with the joint
///     and fixed to the driven link (axial J, transverse J/2), i.e. part of
///     the link's inertia — it enters M(q) and the gyroscopic part of C;
///   - Coriolis, centripetal and gyroscopic terms C(q, q̇) q̇;
///   - gravity g(q) from ArmParams::gravity (world frame).
/// Not included (as in ArmModel::inverse_dynamics): the viscous friction
/// F_v q̇ of Calandra eq. (2) (JointParams::viscous_friction), the compliant
/// end stops, contacts and obstacles. A controller that wants the friction
/// adds b q̇ itself; a learned model (Calandra IV-B) picks it up from data.
///
/// Kinematics: the standard-DH chain of arm_params.h. Each link's dynamics
/// are carried in its joint's rotating frame M_i (z = joint axis, origin at
/// the DH frame i−1 origin), where the joint motion is a pure Rz(q_i); the
/// DH tail Tz(d) Tx(a) Rx(α) is folded into the constant parent-to-child
/// offset and into the link's COM and inertia at construction.
///
/// Model / workspace: ArmRnea is immutable after construction and compute()
/// keeps all its intermediates in fixed-size Eigen objects on the stack, so
/// it allocates nothing, is const and is safe to call from several threads.
/// Inputs are not checked for NaN/Inf (a NaN in gives a NaN out): check at
/// the boundary, as the id_model node does.

#include <Eigen/Core>

#include <array>

#include "sim/arm_params.h"

namespace skinwbc::sim {

class ArmRnea {
 public:
  using Vector = Eigen::Matrix<double, kArmDof, 1>;

  /// Builds the chain from `params` (the same parameters ArmModel takes;
  /// masses and inertias may be scaled, e.g. for a wrong-CAD model). Throws
  /// std::invalid_argument (see validate()) on bad parameters.
  explicit ArmRnea(const ArmParams& params);

  int dof() const { return kArmDof; }

  /// τ = M(q) q̈ + C(q, q̇) q̇ + g(q), N m (Calandra eqs. (1), (12)). No allocation.
  void compute(const Vector& q, const Vector& qd, const Vector& qdd, Vector& tau) const;
  /// Same on raw arrays of kArmDof values (e.g. message fields). No allocation.
  void compute(const double* q, const double* qd, const double* qdd, double* tau) const;

  /// g(q): the torque that holds the arm still at q, N m. No allocation.
  void gravity_torque(const Vector& q, Vector& tau) const;

 private:
  struct Link {
    // Pose of the joint frame M_i at q_i = 0 in the parent's frame (ground
    // for i = 0, M_{i−1} otherwise): X_{P,M_i}(q) = (R_fixed, p) · Rz(q_i).
    Eigen::Matrix3d R_fixed;
    Eigen::Vector3d p;
    double mass = 0;              // kg
    Eigen::Vector3d com;          // COM in M_i, m
    Eigen::Matrix3d inertia;      // central inertia in M_i axes, rotor included, kg m²
  };

  std::array<Link, kArmDof> links_;
  Eigen::Vector3d gravity_;  // world (ground) frame, m/s²
};

}  // namespace skinwbc::sim
