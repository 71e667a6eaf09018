#pragma once
/// @file
/// Desired accelerations of the floating-base humanoid (Yamane sec. III-B):
/// resolved-acceleration tracking of every DoF, the base included, and its
/// contact-consistent modification.
///
/// @verbatim
///   reference pose, u_ref, u̇_ref ──▶ ┌────────────────────┐
///   current pose, u              ──▶ │ desired_accelerations│ ──▶ q̈̂   (eq. 1)
///                                    └────────────────────┘
///   q̈̂, J_c, J̇_c u ──▶ ┌─────────────────────┐ ──▶ q̈̂' = q̈̂ + Δq̈   (eq. 2)
///                       │ ContactConsistency  │ ──▶ report (rank, σ_min, singular)
///                       └─────────────────────┘
/// @endverbatim
///
///   q̈̂ = q̈_ref + k_d (q̇_ref − q̇) + k_p (q_ref − q)          Yamane eq. (1)
///   J_c (q̈̂ + Δq̈) + J̇_c q̇ = 0, Δq̈ of minimum norm          Yamane eq. (2)
///
/// Layout of u (nu = 6 + nj), fixed for the whole stack: [base angular
/// velocity (3, world); base linear velocity (3, world); joint rates (nj)].
/// The "position error" of the base orientation is the rotation vector of
/// R_ref Rᵀ (world frame, shortest way round), so that its derivative is
/// ω_ref − ω in the same frame as u's first three entries.
///
/// Gains (Yamane sec. V-A): k_p = 3 s⁻², k_d = 0.5 s⁻¹ for the root position,
/// k_p = 7 s⁻², k_d = 0.2 s⁻¹ for every other DoF (the base orientation and
/// the joints); TrackingGains::yamane(nj) gives these, any DoF may be changed.
///
/// Eq. (2) is solved with a rank-revealing pseudo-inverse: the Gram matrix
/// G = J_c J_cᵀ (m × m, m = 6 N_c ≤ 12) is diagonalised (Eigen's
/// SelfAdjointEigenSolver), singular values below rank_tolerance · σ_max are
/// dropped (truncated pseudo-inverse: the least-squares, minimum-norm Δq̈),
/// and an optional damping λ gives (G + λ² I)⁻¹ instead (damped least
/// squares). A dropped singular value is reported as kSingular: Δq̈ is then
/// still finite and minimum-norm, but the contact constraint cannot be met
/// exactly. Neither function allocates after construction.

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

namespace skinwbc::whole_body {

/// Per-DoF gains of eq. (1), each of size nu = 6 + nj, in u's layout.
struct TrackingGains {
  Eigen::VectorXd kp;  ///< s⁻²
  Eigen::VectorXd kd;  ///< s⁻¹
  /// Yamane sec. V-A: root position 3 / 0.5, every other DoF 7 / 0.2.
  static TrackingGains yamane(int nj);
};

/// Pose and velocity of the floating-base robot.
struct FloatingBaseState {
  Eigen::Vector3d base_position = Eigen::Vector3d::Zero();                 ///< world, m
  Eigen::Quaterniond base_orientation = Eigen::Quaterniond::Identity();    ///< base → world
  Eigen::VectorXd joint_positions;  ///< nj, rad
  Eigen::VectorXd velocity;         ///< nu = 6 + nj, u's layout
};

/// Reference: a state plus its acceleration u̇_ref (nu, u's layout).
struct FloatingBaseReference {
  FloatingBaseState state;
  Eigen::VectorXd acceleration;  ///< nu
};

/// Yamane eq. (1) for all nu DoF into qdd_hat (size nu). Throws
/// std::invalid_argument naming the field on a size mismatch, a non-unit
/// quaternion (|‖q‖ − 1| > 1e-6) or a non-finite value (a tracking error
/// cannot be made up). No allocation.
void desired_accelerations(const TrackingGains& gains, const FloatingBaseReference& reference,
                           const FloatingBaseState& current, Eigen::Ref<Eigen::VectorXd> qdd_hat);

/// World-frame rotation vector of R_ref Rᵀ (shortest way: angle in [0, π]).
Eigen::Vector3d orientation_error(const Eigen::Quaterniond& reference,
                                  const Eigen::Quaterniond& current);

struct ContactConsistencyOptions {
  double rank_tolerance = 1e-6;  ///< drop σ_k < rank_tolerance · σ_max (relative)
  double damping = 0.0;          ///< λ of damped least squares (m/s² units of J's rows); 0 = none
};

enum class ContactConsistencyStatus {
  kOk,         ///< J_c full row rank: J_c q̈̂' + J̇_c u = 0 holds to rounding
  kSingular,   ///< a singular value was dropped: least-squares Δq̈, constraint not exact
  kNonFinite,  ///< NaN/Inf in an input: q̈̂' = q̈̂ if that is finite, else zero
};

struct ContactConsistencyReport {
  ContactConsistencyStatus status = ContactConsistencyStatus::kOk;
  int rank = 0;            ///< singular values kept
  double sigma_min = 0.0;  ///< smallest singular value of J_c
  double sigma_max = 0.0;  ///< largest
  double residual = 0.0;   ///< ‖J_c q̈̂' + J̇_c u‖ after the modification
};

/// Yamane eq. (2): q̈̂' = q̈̂ + J_c⁺ (−J_c q̈̂ − J̇_c u).
class ContactConsistency {
 public:
  /// nu DoF, m contact rows (6 N_c). Throws std::invalid_argument on sizes
  /// ≤ 0 or m > nu, negative tolerances.
  ContactConsistency(int nu, int m, ContactConsistencyOptions options = {});

  /// J_c (m × nu), J̇_c u (m), q̈̂ (nu) → q̈̂' (nu). Size mismatches throw;
  /// NaN/Inf give kNonFinite and a finite output. No allocation.
  ContactConsistencyReport apply(const Eigen::Ref<const Eigen::MatrixXd>& contact_jacobian,
                                 const Eigen::Ref<const Eigen::VectorXd>& contact_jdot_u,
                                 const Eigen::Ref<const Eigen::VectorXd>& qdd_hat,
                                 Eigen::Ref<Eigen::VectorXd> qdd_hat_prime);

  int nu() const { return nu_; }
  int rows() const { return m_; }

 private:
  int nu_, m_;
  ContactConsistencyOptions options_;
  Eigen::MatrixXd gram_;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig_;
  Eigen::VectorXd r_, y_, tmp_;
};

}  // namespace skinwbc::whole_body
