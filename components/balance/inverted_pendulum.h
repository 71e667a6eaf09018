#pragma once
/// @file
/// The simplified robot model of Yamane's balance controller (Yamane et al.,
/// "Controlling humanoid robots with human motion data", sec. III-A, Fig. 3;
/// Yamane & Hodgins 2009): a point mass at the COM on top of a massless rod
/// of length L with two passive joints θ1, θ2, standing on a mobile base at
/// (x, y) on the floor. The base position is the COP.
///
/// @verbatim
///            ● COM  c = b + L (sin θ1 cos θ2,  sin θ2,  cos θ1 cos θ2)
///           /
///          /  L          θ1: about the world y axis (tilts the COM to +x)
///         /              θ2: about the rotated −x axis (tilts it to +y)
///   ═════■═════  base b = (x, y, 0) = COP, driven by its acceleration u
/// @endverbatim
///
/// State (8, the paper's order): s = (x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2).
/// Input (2): u = (ẍ, ÿ), the base's horizontal acceleration, m/s². An
/// acceleration rather than a force keeps the model independent of the
/// robot's mass; the desired COP is the base position it produces.
///
/// Linearised about upright (θ = θ̇ = 0) the rod's x and y planes decouple:
///   ẍ = u_x,   L θ̈1 = g θ1 − u_x        (and the same for y, θ2, u_y)
/// since the COM's horizontal acceleration ẍ + L θ̈1 equals g θ1 (the rod
/// force is along the rod and balances gravity).
///
/// NonlinearPendulum integrates the exact (spherical-pendulum) dynamics for
/// tests and offline simulation: the relative COM position ρ = c − b obeys
///   ρ̈ = g_vec − a_b + λ ρ,   λ = −(|ρ̇|² + ρ·(g_vec − a_b)) / L²
/// (the constraint |ρ| = L differentiated twice), g_vec = (0, 0, −g).

#include <Eigen/Core>

namespace skinwbc::balance {

constexpr int kPendulumStates = 8;
constexpr int kPendulumInputs = 2;

using PendulumState = Eigen::Matrix<double, kPendulumStates, 1>;
using PendulumA = Eigen::Matrix<double, kPendulumStates, kPendulumStates>;
using PendulumB = Eigen::Matrix<double, kPendulumStates, kPendulumInputs>;
using PendulumGain = Eigen::Matrix<double, kPendulumInputs, kPendulumStates>;

/// Indices into PendulumState.
enum PendulumIndex : int {
  kX = 0, kY = 1, kTheta1 = 2, kTheta2 = 3,
  kXDot = 4, kYDot = 5, kTheta1Dot = 6, kTheta2Dot = 7,
};

struct InvertedPendulumParams {
  double length = 1.0;   ///< L: COM height above the floor when upright, m (> 0)
  double gravity = 9.81; ///< g, m/s² (> 0)
};

/// Throws std::invalid_argument naming the field unless L and g are finite and > 0.
void validate(const InvertedPendulumParams& params);

struct LinearPendulum {
  PendulumA A;  ///< ṡ = A s + B u about upright
  PendulumB B;
};

/// The linearisation above. Throws std::invalid_argument on bad params.
LinearPendulum linearize(const InvertedPendulumParams& params);

/// c − b for joint angles θ1, θ2 and length L (the forward kinematics above).
Eigen::Vector3d com_offset(double theta1, double theta2, double length);

/// The inverse of com_offset and its time derivative: the joint angles and
/// rates of a COM at offset d = c − b (any length |d| > 0, d_z > 0) moving at
/// ḋ = ċ − ḃ relative to the base:
///   θ1 = atan2(d_x, d_z),  θ2 = asin(d_y / |d|).
/// Throws std::invalid_argument if d is not above the floor (d_z <= 0) or
/// any value is non-finite. No allocation.
void angles_from_offset(const Eigen::Vector3d& d, const Eigen::Vector3d& d_dot,
                        Eigen::Vector2d& theta, Eigen::Vector2d& theta_dot);

/// Exact spherical-pendulum dynamics on a base with a prescribed horizontal
/// acceleration (the rod length is kept at L). For tests and simulation;
/// no allocation.
class NonlinearPendulum {
 public:
  explicit NonlinearPendulum(const InvertedPendulumParams& params);

  /// Sets the base position (x, y), base velocity, COM offset direction from
  /// the angles and the COM velocity relative to the base from their rates.
  void set_state(const PendulumState& s);
  /// Adds Δv to the COM velocity (an impulsive push); the component along the
  /// rod is removed (the rod is rigid).
  void push(const Eigen::Vector3d& delta_com_velocity);

  /// Advances by dt with the base acceleration u held constant, with
  /// `substeps` classical RK4 steps; the length is re-projected to L.
  void step(double dt, const Eigen::Vector2d& base_acceleration, int substeps = 4);

  Eigen::Vector2d base() const { return base_; }
  Eigen::Vector2d base_velocity() const { return base_velocity_; }
  Eigen::Vector3d com() const;
  Eigen::Vector3d com_velocity() const;
  /// The model state (angles from the offset, see angles_from_offset).
  PendulumState state() const;

 private:
  Eigen::Matrix<double, 6, 1> derivative(const Eigen::Matrix<double, 6, 1>& y,
                                         const Eigen::Vector2d& a) const;

  double length_;
  double gravity_;
  Eigen::Vector2d base_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d base_velocity_ = Eigen::Vector2d::Zero();
  Eigen::Vector3d rho_;      // c − b
  Eigen::Vector3d rho_dot_;  // ċ − ḃ
};

}  // namespace skinwbc::balance
