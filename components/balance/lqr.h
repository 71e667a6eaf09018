#pragma once
/// @file
/// Continuous-time linear-quadratic regulator, the balance-controller design
/// Yamane sec. III-A names as the alternative to pole assignment:
///
///   minimise ∫ (xᵀ Q x + uᵀ R u) dt  subject to ẋ = A x + B u
///   u = −K x,   K = R⁻¹ Bᵀ P,
///   Aᵀ P + P A − P G P + Q = 0,   G = B R⁻¹ Bᵀ          (CARE)
///
/// The CARE is solved through the stable invariant subspace of the
/// Hamiltonian H = [A −G; −Q −Aᵀ], found with the matrix sign function
/// (Newton iteration Z ← (Z/c + c Z⁻¹)/2 with determinantal scaling
/// c = |det Z|^(1/2n); Roberts 1980, Byers 1987, Gardiner & Laub 1986):
/// with W = sign(H), P is the least-squares solution of
///   [W12; W22 + I] P = −[W11 + I; W21]
/// (orthogonal QR), symmetrised, then polished by Newton–Kleinman steps
/// (each a Lyapunov equation solved through its Kronecker form) while they
/// reduce the residual. The sign iteration never needs an eigen-
/// decomposition or Schur reordering, and it fails loudly (sign(H)² ≠ I) when
/// H has eigenvalues on the imaginary axis, i.e. when (A, B) is not
/// stabilisable or (Q, A) not detectable.
///
/// Verified before returning: the relative CARE residual
///   ‖Aᵀ P + P A − P G P + Q‖_F / (‖Q‖_F + 2 ‖A‖_F ‖P‖_F + ‖G‖_F ‖P‖_F²)
/// ≤ options.residual_rtol and every eigenvalue of A − B K in the open left
/// half plane; otherwise std::runtime_error.
///
/// Design-time code: allocates freely.

#include <Eigen/Core>

namespace skinwbc::balance {

struct LqrOptions {
  int max_sign_iterations = 100;
  double sign_tol = 1e-13;        ///< stop when ‖Z_{k+1} − Z_k‖_1 ≤ tol ‖Z_{k+1}‖_1
  int max_refinement_steps = 3;   ///< Newton–Kleinman polish steps (n ≤ 40 only)
  double residual_rtol = 1e-10;   ///< accepted relative CARE residual
};

struct LqrResult {
  Eigen::MatrixXd K;  ///< m × n, u = −K x
  Eigen::MatrixXd P;  ///< n × n symmetric positive semi-definite CARE solution
  double residual = 0.0;  ///< relative CARE residual (see above)
  Eigen::VectorXcd closed_loop_poles;  ///< eig(A − B K)
  int sign_iterations = 0;
  int refinement_steps = 0;  ///< Newton–Kleinman steps kept
};

/// Throws std::invalid_argument on bad input: A not n × n (n ≥ 1), B not
/// n × m (m ≥ 1), Q not n × n symmetric positive semi-definite, R not m × m
/// symmetric positive definite, or any value non-finite (the message names
/// the field, expected vs got). std::runtime_error if the CARE has no
/// stabilising solution or the verification fails.
LqrResult lqr(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
              const Eigen::MatrixXd& R, const LqrOptions& options = {});

/// The relative CARE residual of P (see above), for tests and diagnostics.
double care_residual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                     const Eigen::MatrixXd& R, const Eigen::MatrixXd& P);

}  // namespace skinwbc::balance
