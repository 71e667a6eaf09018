#include "components/balance/lqr.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <unsupported/Eigen/KroneckerProduct>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace skinwbc::balance {
namespace {

using Eigen::MatrixXd;

std::string shape(Eigen::Index r, Eigen::Index c) {
  return std::to_string(r) + " x " + std::to_string(c);
}

void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument("lqr: " + message);
}

void check_square_symmetric(const MatrixXd& M, Eigen::Index n, const char* name) {
  require(M.rows() == n && M.cols() == n,
          std::string(name) + ": expected " + shape(n, n) + ", got " + shape(M.rows(), M.cols()));
  require(M.allFinite(), std::string(name) + ": expected finite entries, got NaN/Inf");
  const double asym = (M - M.transpose()).norm();
  std::ostringstream os;
  os << name << ": expected a symmetric matrix, got ||M - M^T||_F = " << asym;
  require(asym <= 1e-12 * (1.0 + M.norm()), os.str());
}

MatrixXd gain_term(const MatrixXd& B, const Eigen::LLT<MatrixXd>& R_llt) {
  return B * R_llt.solve(B.transpose());  // G = B R⁻¹ Bᵀ
}

double relative_residual(const MatrixXd& A, const MatrixXd& G, const MatrixXd& Q, const MatrixXd& P) {
  const MatrixXd res = A.transpose() * P + P * A - P * G * P + Q;
  const double p = P.norm();
  const double scale = Q.norm() + 2.0 * A.norm() * p + G.norm() * p * p;
  return res.norm() / (scale > 0 ? scale : 1.0);
}

// Solves Fᵀ X + X F = −C (C symmetric) by the Kronecker form; n ≤ ~40.
MatrixXd solve_lyapunov(const MatrixXd& F, const MatrixXd& C) {
  const Eigen::Index n = F.rows();
  const MatrixXd I = MatrixXd::Identity(n, n);
  const MatrixXd L = Eigen::kroneckerProduct(I, F.transpose()).eval() +
                     Eigen::kroneckerProduct(F.transpose(), I).eval();
  const Eigen::VectorXd c = -Eigen::Map<const Eigen::VectorXd>(C.data(), n * n);
  const Eigen::VectorXd x = L.partialPivLu().solve(c);
  const MatrixXd X = Eigen::Map<const MatrixXd>(x.data(), n, n);
  return 0.5 * (X + X.transpose());
}

}  // namespace

double care_residual(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                     const MatrixXd& P) {
  Eigen::LLT<MatrixXd> R_llt(R);
  if (R_llt.info() != Eigen::Success) throw std::invalid_argument("care_residual: R: expected positive definite");
  return relative_residual(A, gain_term(B, R_llt), Q, P);
}

LqrResult lqr(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
              const LqrOptions& options) {
  const Eigen::Index n = A.rows();
  require(n >= 1 && A.cols() == n,
          "A: expected a square n x n matrix with n >= 1, got " + shape(A.rows(), A.cols()));
  require(A.allFinite(), "A: expected finite entries, got NaN/Inf");
  require(B.rows() == n && B.cols() >= 1,
          "B: expected " + std::to_string(n) + " x m with m >= 1, got " + shape(B.rows(), B.cols()));
  require(B.allFinite(), "B: expected finite entries, got NaN/Inf");
  const Eigen::Index m = B.cols();
  check_square_symmetric(Q, n, "Q");
  check_square_symmetric(R, m, "R");
  {
    const double qmin = Eigen::SelfAdjointEigenSolver<MatrixXd>(Q, Eigen::EigenvaluesOnly).eigenvalues()(0);
    std::ostringstream os;
    os << "Q: expected positive semi-definite, got smallest eigenvalue " << qmin;
    require(qmin >= -1e-12 * (1.0 + Q.norm()), os.str());
    const double rmin = Eigen::SelfAdjointEigenSolver<MatrixXd>(R, Eigen::EigenvaluesOnly).eigenvalues()(0);
    std::ostringstream osr;
    osr << "R: expected positive definite, got smallest eigenvalue " << rmin;
    require(rmin > 1e-14 * R.norm() && rmin > 0, osr.str());
  }
  require(options.max_sign_iterations >= 1 && options.sign_tol > 0 && options.residual_rtol > 0 &&
              options.max_refinement_steps >= 0,
          "options: expected max_sign_iterations >= 1, max_refinement_steps >= 0 and positive tolerances");

  const Eigen::LLT<MatrixXd> R_llt(R);
  const MatrixXd G = gain_term(B, R_llt);

  // Hamiltonian H = [A −G; −Q −Aᵀ] and its matrix sign by scaled Newton.
  MatrixXd Zk(2 * n, 2 * n);
  Zk << A, -G, -Q, -A.transpose();
  LqrResult result;
  bool converged = false;
  for (int k = 0; k < options.max_sign_iterations && !converged; ++k) {
    const Eigen::PartialPivLU<MatrixXd> lu(Zk);
    // log|det Z| from the LU's diagonal (no overflow); determinantal scaling.
    double log_det = 0.0;
    for (Eigen::Index i = 0; i < 2 * n; ++i) log_det += std::log(std::abs(lu.matrixLU()(i, i)));
    if (!std::isfinite(log_det)) {
      throw std::runtime_error(
          "lqr: the Hamiltonian is singular: the CARE has no stabilising solution "
          "((A, B) not stabilisable or (Q, A) not detectable)");
    }
    const double c = std::exp(log_det / static_cast<double>(2 * n));
    const MatrixXd Znext = 0.5 * (Zk / c + c * lu.inverse());
    const double change = (Znext - Zk).lpNorm<1>();
    converged = change <= options.sign_tol * Znext.lpNorm<1>();
    Zk = Znext;
    result.sign_iterations = k + 1;
  }
  const MatrixXd I2 = MatrixXd::Identity(2 * n, 2 * n);
  const double involution_error = (Zk * Zk - I2).norm() / (2.0 * static_cast<double>(n));
  if (!Zk.allFinite() || involution_error > 1e-6) {
    std::ostringstream os;
    os << "lqr: the Hamiltonian's sign iteration did not converge (||sign(H)^2 - I|| = " << involution_error
       << "): H has eigenvalues on or near the imaginary axis, i.e. (A, B) is not stabilisable or "
          "(Q, A) not detectable";
    throw std::runtime_error(os.str());
  }

  // Stable invariant subspace span[I; P]: (W + I) [I; P] = 0.
  const MatrixXd In = MatrixXd::Identity(n, n);
  MatrixXd lhs(2 * n, n), rhs(2 * n, n);
  lhs << Zk.topRightCorner(n, n), Zk.bottomRightCorner(n, n) + In;
  rhs << -(Zk.topLeftCorner(n, n) + In), -Zk.bottomLeftCorner(n, n);
  MatrixXd P = lhs.colPivHouseholderQr().solve(rhs);
  P = 0.5 * (P + P.transpose());
  result.residual = relative_residual(A, G, Q, P);

  // Newton–Kleinman polish: (A − G P_k)ᵀ P + P (A − G P_k) = −(Q + P_k G P_k).
  if (n <= 40) {
    for (int k = 0; k < options.max_refinement_steps; ++k) {
      const MatrixXd F = A - G * P;
      const MatrixXd Pn = solve_lyapunov(F, Q + P * G * P);
      const double r = relative_residual(A, G, Q, Pn);
      if (!Pn.allFinite() || !(r < result.residual)) break;
      P = Pn;
      result.residual = r;
      ++result.refinement_steps;
    }
  }

  result.P = P;
  result.K = R_llt.solve(B.transpose() * P);
  if (!result.K.allFinite()) throw std::runtime_error("lqr: the gain is not finite");
  Eigen::EigenSolver<MatrixXd> es(A - B * result.K, /*computeEigenvectors=*/false);
  result.closed_loop_poles = es.eigenvalues();
  if (!(result.residual <= options.residual_rtol)) {
    std::ostringstream os;
    os << "lqr: CARE residual " << result.residual << " above the accepted " << options.residual_rtol;
    throw std::runtime_error(os.str());
  }
  const double max_real = result.closed_loop_poles.real().maxCoeff();
  if (!(max_real < 0)) {
    std::ostringstream os;
    os << "lqr: the closed loop is not stable (max Re eig(A - B K) = " << max_real
       << "): (A, B) not stabilisable or (Q, A) not detectable";
    throw std::runtime_error(os.str());
  }
  return result;
}

}  // namespace skinwbc::balance
