#pragma once
/// @file
/// Yamane's balance controller (Yamane et al., sec. III-A): a state feedback
/// on the 3-D two-joint inverted pendulum on a mobile base
/// (inverted_pendulum.h) that turns a reference COM into a desired COP.
///
/// @verbatim
///                          ┌────────────────────────────────┐
///   COM reference (3) ───▶ │        BalanceController       │ ──▶ desired COP (2)
///   COM measured  (3) ───▶ │  s = state(COM, COP, ḃ)        │ ──▶ predicted COM (3)
///   COM velocity  (3) ───▶ │  u = −K (s − s_ref)            │ ──▶ base acceleration u (2)
///   COP           (2) ───▶ │  s⁺ = A_d s + B_d u  (ZOH, dt) │
///                          └────────────────────────────────┘
/// @endverbatim
///
/// Per update (period dt):
///   1. Model state from the measurements (angles exact, not linearised):
///        d = c − (p, 0),   ḋ = ċ − (ḃ, 0)
///        θ1 = atan2(d_x, d_z),  θ2 = asin(d_y/|d|),  θ̇ from ḋ (angles_from_offset)
///        s = (p, θ, ḃ, θ̇)
///      p is BalanceInput::cop: the measured COP, or the previous desired COP
///      if the caller has no COP measurement (the caller chooses). ḃ, the
///      base velocity, is the controller's own: the model's base velocity
///      after the previous update, i.e. the rate of the desired-COP trajectory
///      it commands (zero after construction or reset()). Differencing a
///      measured COP would feed its noise straight into the gain.
///   2. Reference: s_ref = (c_ref,x, c_ref,y, 0, 0, 0, 0, 0, 0): the base
///      under the reference COM, upright and still. c_ref,z is not used (the
///      pendulum length is the configured COM height L).
///   3. u = −K (s − s_ref), K 2 × 8 by pole placement (default, the paper's
///      poles, Yamane sec. V) or LQR (gains designed in continuous time).
///   4. s⁺ = A_d s + B_d u, the linear model's exact zero-order-hold step
///      (A_d = e^{A dt}, B_d = ∫₀^dt e^{Aτ} dτ B, by Eigen's matrix
///      exponential at construction). Desired COP = the base position of s⁺,
///      predicted COM = (base of s⁺, 0) + com_offset(θ of s⁺, L).
///   5. If a support box is configured the desired COP is clamped to it; a
///      clamped axis also zeroes the controller's base velocity on that axis
///      (the base stops at the edge). Clamping means the pendulum can no
///      longer be balanced by the COP alone: BalanceOutput::cop_clamped says so.
/// Construction checks that the sampled closed loop A_d − B_d K is stable at
/// this dt (spectral radius < 1), so too slow a period for the poles throws.
///
/// Real time: update() allocates nothing (fixed-size Eigen only) and is
/// O(8²). Construction allocates (the gain design). Inputs are checked:
/// non-finite values or a COM not above the COP throw std::invalid_argument
/// naming the field; a non-finite result throws std::runtime_error and
/// leaves the controller's state unchanged. Nothing non-finite is output.

#include <Eigen/Core>

#include <complex>

#include "components/balance/inverted_pendulum.h"

namespace skinwbc::balance {

enum class GainDesign {
  kPolePlacement,  ///< KNV pole placement at BalanceControllerConfig::poles
  kLqr,            ///< LQR with BalanceControllerConfig::lqr_q, lqr_r
};

using PendulumPoles = Eigen::Matrix<std::complex<double>, kPendulumStates, 1>;

/// (−70, −69.5, −69.3, −69.8, −5, −4.8, −4.7, −4.9), Yamane sec. V.
PendulumPoles yamane_poles();
/// Default LQR weights: diag(100, 100, 100, 100, 1, 1, 1, 1), R = 0.01 I.
PendulumA default_lqr_q();
Eigen::Matrix2d default_lqr_r();

struct BalanceControllerConfig {
  InvertedPendulumParams pendulum;       ///< L = the COM height, g
  double dt = 0.001;                     ///< control period, s (> 0)
  GainDesign design = GainDesign::kPolePlacement;
  PendulumPoles poles = yamane_poles();  ///< closed-loop poles (kPolePlacement)
  PendulumA lqr_q = default_lqr_q();     ///< state weight (kLqr), symmetric PSD
  Eigen::Matrix2d lqr_r = default_lqr_r();  ///< input weight (kLqr), symmetric PD
  bool clamp_cop = false;                ///< clamp the desired COP to [cop_min, cop_max]
  Eigen::Vector2d cop_min = Eigen::Vector2d::Constant(-0.1);  ///< m, world x, y
  Eigen::Vector2d cop_max = Eigen::Vector2d::Constant(0.1);   ///< m, world x, y
};

struct BalanceInput {
  Eigen::Vector3d com_reference = Eigen::Vector3d::Zero();  ///< reference COM, m (world)
  Eigen::Vector3d com = Eigen::Vector3d::Zero();            ///< measured COM, m (world, z above the floor)
  Eigen::Vector3d com_velocity = Eigen::Vector3d::Zero();   ///< measured COM velocity, m/s
  Eigen::Vector2d cop = Eigen::Vector2d::Zero();            ///< measured (or previous desired) COP, m
};

/// Throws std::invalid_argument naming the field unless the COM, its
/// velocity and the reference COM of `in` are finite and the COM is above
/// the floor: the pendulum a controller is built on and updated with
/// (update() checks this, and the COP). Allocates only when it throws.
void check_pendulum_input(const BalanceInput& in);

struct BalanceOutput {
  Eigen::Vector2d cop_desired = Eigen::Vector2d::Zero();  ///< base position after dt (clamped), m
  Eigen::Vector3d com_predicted = Eigen::Vector3d::Zero();  ///< the model's COM after dt, m
  Eigen::Vector2d base_acceleration = Eigen::Vector2d::Zero();  ///< u, m/s²
  PendulumState state = PendulumState::Zero();            ///< s, from the inputs
  PendulumState state_predicted = PendulumState::Zero();  ///< s⁺ (before clamping)
  bool cop_clamped = false;                               ///< the support box was hit
};

class BalanceController {
 public:
  /// Designs K and discretises the model. Throws std::invalid_argument on a
  /// bad config (field named), std::runtime_error if the design fails or the
  /// sampled closed loop is unstable at dt.
  explicit BalanceController(const BalanceControllerConfig& config);

  /// One control period (steps 1–5 above). No allocation.
  void update(const BalanceInput& in, BalanceOutput& out);

  /// Forgets the controller's base velocity (sets it to `base_velocity`).
  void reset(const Eigen::Vector2d& base_velocity = Eigen::Vector2d::Zero());

  const BalanceControllerConfig& config() const { return config_; }
  const PendulumGain& gain() const { return K_; }
  const LinearPendulum& model() const { return model_; }
  const PendulumA& discrete_a() const { return Ad_; }
  const PendulumB& discrete_b() const { return Bd_; }
  /// κ₂ of the closed-loop eigenvectors (pole placement) or 0 (LQR).
  double eigenvector_condition() const { return eigenvector_condition_; }
  /// Spectral radius of A_d − B_d K (< 1).
  double sampled_spectral_radius() const { return spectral_radius_; }
  Eigen::Vector2d base_velocity() const { return base_velocity_; }

 private:
  BalanceControllerConfig config_;
  LinearPendulum model_;
  PendulumGain K_;
  PendulumA Ad_;
  PendulumB Bd_;
  double eigenvector_condition_ = 0.0;
  double spectral_radius_ = 0.0;
  Eigen::Vector2d base_velocity_ = Eigen::Vector2d::Zero();  // ḃ, the controller's state
};

}  // namespace skinwbc::balance
