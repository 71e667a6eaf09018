#pragma once
/// @file
/// Beyond the paper: Yamane's whole-body cost (eq. 18 under eq. 19, see
/// floating_base_wbo.h) with inequality constraints on the contact wrenches
/// and joint torques, solved as a dense convex QP
///
///   min_x ½ xᵀ H x + gᵀ x   s.t.   A x ≥ b,     x = [τ_J; f_c]
///
/// @verbatim
///   WboInput (as for FloatingBaseWbo) ──▶ ┌───────────┐ ──▶ WboOutput (τ_J, f_c, q̈, Z, status,
///   foot yaw (set_foot_yaw)           ──▶ │ ContactQp │      qp_iterations, active_constraints)
///                                         └───────────┘
/// @endverbatim
///
/// Constraints per contact i (flat feet: sole parallel to the ground, normal
/// = world z; the sole rectangle is centred on the contact point r_i, with
/// half-lengths (lx, ly) along the foot's x, y axes, the foot turned by its
/// yaw ψ_i about world z; F' = R_z(ψ_i)ᵀ F and N' likewise are the wrench in
/// the foot frame):
///   - unilateral:  F_z ≥ f_min
///   - friction:    |F'_x| ≤ μ' F_z, |F'_y| ≤ μ' F_z with μ' = μ / √2: the
///                  4-sided pyramid inscribed in the cone of coefficient μ
///   - COP in sole: |N'_y| ≤ lx F_z, |N'_x| ≤ ly F_z (the COP offset from
///                  r_i is (−N'_y, N'_x) / F_z)
///   - yaw moment:  |N_z| ≤ k_yaw F_z, k_yaw = μ' min(lx, ly) unless given — a
///                  simple bound, not the exact wrench cone of a rectangle
/// and for each joint |τ_j| ≤ τ_max,j (if ContactQpOptions::torque_limit is
/// non-empty). 11 N_c + 2 nj rows. With q̈ free (eq. 19 is eliminated, not
/// constrained) these rows are always jointly feasible — τ_J = 0 and
/// f_i = (0, 0, f_min, 0, 0, 0) satisfy them — so kQpInfeasible from
/// ContactQp means numerical breakdown; the raw solver's infeasibility
/// report is tested on its own.
///
/// Solver: GoldfarbIdnaniQp, the dual active-set method of Goldfarb & Idnani
/// (Math. Prog. 27, 1983) written here: Debian 12 ships no C++ QP library
/// that fits a small dense problem at 1 kHz without allocating (OSQP,
/// qpOASES, quadprog++, eiquadprog, ProxSuite are not packaged; COIN-OR Clp's
/// quadratic mode targets large sparse problems, CGAL's QP solver is
/// exact-arithmetic), so it is ~200 lines of our own, checked against
/// python3-cvxopt in tests/unit/contact_qp_test.cc. It starts from the unconstrained minimum
/// (the analytic solution of FloatingBaseWbo), adds violated constraints
/// one at a time keeping dual feasibility, and keeps H⁻¹ = J Jᵀ and the
/// active normals' factor R up to date with orthogonal transformations (a
/// Householder reflection to add, Givens rotations to drop: numerically
/// stable, no normal equations). Warm start: the constraints active at the
/// previous solve are tried first when violated, which in a slowly moving
/// control loop usually makes every step a full step. Iterations are
/// bounded (max_iterations); running out, or a violated constraint that no
/// step can satisfy (infeasible), gives a status and the fallback command
/// of FloatingBaseWbo::fail().
///
/// Real time: construction preallocates everything; solve() allocates
/// nothing (tested).

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Householder>

#include <vector>

#include "components/whole_body/floating_base_wbo.h"

namespace skinwbc::whole_body {

enum class QpStatus {
  kOptimal = 0,
  kInfeasible,       ///< a violated constraint is linearly dependent on the active ones with no dual step
  kIterationLimit,   ///< max_iterations add/drop steps
  kNotConvex,        ///< Cholesky of H failed
  kNonFiniteInput,
};

const char* to_string(QpStatus status);

struct QpOptions {
  int max_iterations = 200;            ///< add + drop steps per solve
  double feasibility_tolerance = 1e-9; ///< a_iᵀ x − b_i ≥ −tol ‖a_i‖ counts as satisfied
  bool warm_start = true;              ///< try the previous active set first
};

struct QpResult {
  QpStatus status = QpStatus::kOptimal;
  int iterations = 0;
  int active = 0;          ///< size of the final active set
  double objective = 0.0;  ///< ½ xᵀ H x + gᵀ x
};

/// min ½ xᵀ H x + gᵀ x s.t. A x ≥ b, H symmetric positive definite (n × n),
/// A (p × n) with p ≤ max_constraints.
class GoldfarbIdnaniQp {
 public:
  GoldfarbIdnaniQp(int n, int max_constraints, QpOptions options = {});

  /// Sizes must match (throws std::invalid_argument). On a status other
  /// than kOptimal x holds the last (finite) iterate, or zero for bad input:
  /// do not command it. No allocation.
  QpResult solve(const Eigen::Ref<const Eigen::MatrixXd>& hessian, const Eigen::Ref<const Eigen::VectorXd>& gradient,
                 const Eigen::Ref<const Eigen::MatrixXd>& a, const Eigen::Ref<const Eigen::VectorXd>& b,
                 Eigen::Ref<Eigen::VectorXd> x);

  /// Indices (rows of A) of the active set at the last solution; its
  /// Lagrange multipliers (≥ 0) in the same order.
  const std::vector<int>& active_set() const { return active_; }
  const Eigen::VectorXd& multipliers() const { return u_; }  ///< first active_set().size() entries
  void clear_warm_start() { warm_.clear(); }
  int size() const { return n_; }
  int max_constraints() const { return p_max_; }

 private:
  bool add_constraint();            // uses d_, extends R and active_
  void drop_constraint(int k);      // k = position in active_
  int n_, p_max_;
  QpOptions options_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::MatrixXd j_, r_;
  Eigen::VectorXd hh_, work_, col_;  // Householder vector, its workspace, a column
  Eigen::VectorXd d_, z_, rr_, u_, np_, s_, row_norm_;
  std::vector<int> active_, warm_;
  std::vector<char> is_active_, in_warm_;
  int q_ = 0;
};

struct ContactQpOptions {
  double mu = 0.5;                    ///< Coulomb friction coefficient
  double min_normal_force = 10.0;     ///< f_min, N
  double sole_half_length_x = 0.10;   ///< lx, m (foot frame x, forward)
  double sole_half_length_y = 0.05;   ///< ly, m
  double yaw_coefficient = -1.0;      ///< k_yaw, m; < 0 → μ' min(lx, ly)
  Eigen::VectorXd torque_limit;       ///< τ_max (nj, > 0), empty = none
  QpOptions qp;
};

class ContactQp {
 public:
  /// Throws std::invalid_argument on bad sizes/options (μ ≤ 0, lx, ly ≤ 0,
  /// τ_max of the wrong size or ≤ 0, f_min < 0).
  ContactQp(int nj, int n_contacts, WboOptions wbo_options = {}, ContactQpOptions options = {});

  WboInput make_input() const { return wbo_.make_input(); }
  WboOutput make_output() const { return wbo_.make_output(); }
  /// Yaw ψ_i of each foot about world z (N_c values, rad), 0 by default.
  void set_foot_yaw(const Eigen::Ref<const Eigen::VectorXd>& yaw);

  /// One cycle (eq. 17 update, cost, QP). Returns out.status. No allocation.
  WboStatus solve(const WboInput& in, WboOutput& out);

  /// The constraint rows A x ≥ b of the current foot yaws.
  const Eigen::MatrixXd& constraint_matrix() const { return a_; }
  const Eigen::VectorXd& constraint_bound() const { return b_; }
  const FloatingBaseWbo& wbo() const { return wbo_; }
  FloatingBaseWbo& wbo() { return wbo_; }
  const QpResult& last_qp() const { return last_; }

 private:
  void build_constraints();
  int nj_, nc_;
  ContactQpOptions options_;
  FloatingBaseWbo wbo_;
  GoldfarbIdnaniQp qp_;
  Eigen::VectorXd yaw_;
  Eigen::MatrixXd a_;
  Eigen::VectorXd b_, x_;
  QpResult last_;
};

}  // namespace skinwbc::whole_body
