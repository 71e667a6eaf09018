#pragma once
/// @file
/// Multi-input pole placement by the robust eigenstructure-assignment method
/// of Kautsky, Nichols & Van Dooren ("Robust pole assignment in linear state
/// feedback", Int. J. Control 41(5), 1985), method 0 — the method of MATLAB
/// `place` and scipy `place_poles(method="KNV0")` — extended to complex
/// conjugate pole pairs. Used to design Yamane's balance controller, whose
/// poles are (−70, −69.5, −69.3, −69.8, −5, −4.8, −4.7, −4.9) (Yamane sec. V).
///
///   find K (m × n) such that  eig(A − B K) = {λ_1 … λ_n}
///
/// Method, all with orthogonal decompositions (no Ackermann formula, no
/// controllability matrix, whose conditioning grows geometrically with n):
///   1. B = [U0 U1] [Z; 0] (Householder QR; B must have full column rank m).
///   2. For each λ_j the admissible closed-loop eigenvectors are
///      S_j = ker(U1ᵀ (A − λ_j I)), an m-dimensional subspace (QR of its
///      adjoint).
///   3. Choose one unit eigenvector x_j ∈ S_j per pole so that the
///      eigenvector matrix X = [x_1 … x_n] is as well conditioned as
///      possible: sweeps of rank-one updates that each maximise |det X| over
///      one column (KNV method 0). A real pole's x_j is the projection on S_j
///      of the unit normal to the other columns. A complex pair (λ, λ̄) takes
///      x and x̄; x = S_j c maximises |det X| exactly over the pair, c being
///      the extreme eigenvector of an m × m Hermitian form built from the
///      2-D real complement of the other columns.
///   4. A − B K = X Λ X⁻¹ (in real form: Re/Im columns and 2 × 2 blocks),
///      K = Z⁻¹ U0ᵀ (A − X Λ X⁻¹).
/// The eigenvalues of A − B K are then computed and matched to the request;
/// a relative error above the verification tolerance throws. The condition
/// number of X (unit columns) is reported: it bounds how far a perturbation
/// of K moves the closed-loop poles (Bauer–Fike), i.e. how robust the
/// design is, and is what the sweeps minimise.
///
/// Preconditions (checked; std::invalid_argument with the field and the
/// expected vs got value): A square n × n and B n × m with n, m ≥ 1, all
/// finite; rank B = m; (A, B) controllable (PBH rank test at each eigenvalue
/// of A, by SVD); n poles, finite, complex ones in exact conjugate pairs; no
/// pole repeated more than m times.
///
/// Design-time code: allocates freely (dynamic Eigen matrices).

#include <Eigen/Core>

namespace skinwbc::balance {

struct PolePlacementOptions {
  int max_sweeps = 100;            ///< KNV0 sweeps over all columns (at most)
  double sweep_rtol = 1e-6;        ///< stop when |det X| changes by less than this, relative
  double verify_rtol = 1e-6;       ///< throw if a pole is off by more than this × max(|λ|, 1)
  double controllability_rtol = 1e-9;  ///< PBH: σ_min([A − λI, B]) > rtol · ‖[A B]‖_F
};

struct PolePlacementResult {
  Eigen::MatrixXd K;                ///< m × n: eig(A − B K) are the requested poles
  Eigen::VectorXcd achieved_poles;  ///< eig(A − B K), entry i matched to requested pole i
  double max_relative_error = 0.0;  ///< max_i |achieved_i − λ_i| / max(|λ_i|, 1)
  double eigenvector_condition = 0.0;  ///< κ₂(X), X's columns of unit norm
  int sweeps = 0;                   ///< KNV0 sweeps done
};

/// KNV method 0 as described above. Throws std::invalid_argument on bad
/// input (see the preconditions), std::runtime_error if the verification of
/// the closed-loop poles fails (a numerically hopeless request).
PolePlacementResult place_poles(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                const Eigen::VectorXcd& poles,
                                const PolePlacementOptions& options = {});

/// PBH test by SVD: rank [A − λI, B] = n for every eigenvalue λ of A, with
/// σ_min > rtol · ‖[A B]‖_F. Throws std::invalid_argument on bad shapes or
/// non-finite values.
bool is_controllable(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double rtol = 1e-9);

}  // namespace skinwbc::balance
