#include "components/balance/pole_placement.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace skinwbc::balance {
namespace {

using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;
using cd = std::complex<double>;

std::string shape(Eigen::Index r, Eigen::Index c) {
  return std::to_string(r) + " x " + std::to_string(c);
}

void check_system(const MatrixXd& A, const MatrixXd& B, const char* fn) {
  if (A.rows() < 1 || A.rows() != A.cols()) {
    throw std::invalid_argument(std::string(fn) + ": A: expected a square n x n matrix with n >= 1, got " +
                                shape(A.rows(), A.cols()));
  }
  if (B.rows() != A.rows() || B.cols() < 1) {
    throw std::invalid_argument(std::string(fn) + ": B: expected " + std::to_string(A.rows()) +
                                " x m with m >= 1 (rows = A's), got " + shape(B.rows(), B.cols()));
  }
  if (!A.allFinite()) throw std::invalid_argument(std::string(fn) + ": A: expected finite entries, got NaN/Inf");
  if (!B.allFinite()) throw std::invalid_argument(std::string(fn) + ": B: expected finite entries, got NaN/Inf");
}

// Smallest singular value of [A − λI, B] over the eigenvalues λ of A, and the
// eigenvalue where it is attained.
double pbh_margin(const MatrixXd& A, const MatrixXd& B, cd& worst_mode) {
  const Eigen::Index n = A.rows(), m = B.cols();
  Eigen::EigenSolver<MatrixXd> es(A, /*computeEigenvectors=*/false);
  if (es.info() != Eigen::Success) throw std::runtime_error("is_controllable: eigenvalues of A did not converge");
  MatrixXcd M(n, n + m);
  M.rightCols(m) = B.cast<cd>();
  double worst = std::numeric_limits<double>::infinity();
  for (Eigen::Index k = 0; k < n; ++k) {
    const cd lambda = es.eigenvalues()(k);
    M.leftCols(n) = A.cast<cd>();
    M.leftCols(n).diagonal().array() -= lambda;
    const double s = Eigen::JacobiSVD<MatrixXcd>(M).singularValues()(n - 1);
    if (s < worst) {
      worst = s;
      worst_mode = lambda;
    }
  }
  return worst;
}

double system_norm(const MatrixXd& A, const MatrixXd& B) {
  return std::sqrt(A.squaredNorm() + B.squaredNorm());
}

// Orthonormal basis (n × (n − k)) of the orthogonal complement of range(C),
// C n × k real: the trailing columns of C's full Householder Q.
MatrixXd complement(const MatrixXd& C) {
  const Eigen::Index n = C.rows(), k = C.cols();
  if (k == 0) return MatrixXd::Identity(n, n);
  Eigen::HouseholderQR<MatrixXd> qr(C);
  const MatrixXd Q = qr.householderQ() * MatrixXd::Identity(n, n);
  return Q.rightCols(n - k);
}

// X without the columns [col, col + width).
MatrixXd drop_columns(const MatrixXd& X, Eigen::Index col, Eigen::Index width) {
  const Eigen::Index n = X.cols();
  MatrixXd C(X.rows(), n - width);
  C.leftCols(col) = X.leftCols(col);
  C.rightCols(n - col - width) = X.rightCols(n - col - width);
  return C;
}

// One real pole or one conjugate pair (λ, λ̄), Im λ > 0, in the working
// order; a pair takes two adjacent columns of X (Re x, Im x).
struct Group {
  bool is_pair = false;
  cd lambda;
  Eigen::Index col = 0;
  int occurrence = 0;   // how many equal poles (or pairs) came before this one
  MatrixXcd S;          // n × m orthonormal basis of ker(U1ᵀ (A − λ I)); real for a real pole
};

bool same_pole(cd a, cd b) {
  return std::abs(a - b) <= 1e-10 * std::max(1.0, std::abs(a));
}

double abs_det(const MatrixXd& X) {
  return std::abs(Eigen::FullPivLU<MatrixXd>(X).determinant());
}

}  // namespace

bool is_controllable(const MatrixXd& A, const MatrixXd& B, double rtol) {
  check_system(A, B, "is_controllable");
  cd mode;
  return pbh_margin(A, B, mode) > rtol * system_norm(A, B);
}

PolePlacementResult place_poles(const MatrixXd& A, const MatrixXd& B, const VectorXcd& poles,
                                const PolePlacementOptions& options) {
  check_system(A, B, "place_poles");
  const Eigen::Index n = A.rows(), m = B.cols();
  if (poles.size() != n) {
    throw std::invalid_argument("place_poles: poles: expected " + std::to_string(n) +
                                " poles (one per state), got " + std::to_string(poles.size()));
  }
  if (!poles.allFinite()) throw std::invalid_argument("place_poles: poles: expected finite values, got NaN/Inf");
  if (options.max_sweeps < 0 || !(options.verify_rtol > 0) || !(options.controllability_rtol > 0) ||
      !(options.sweep_rtol >= 0)) {
    throw std::invalid_argument("place_poles: options: expected max_sweeps >= 0 and positive tolerances");
  }

  // -- rank of B and controllability --------------------------------------
  {
    const VectorXd sv = Eigen::JacobiSVD<MatrixXd>(B).singularValues();
    Eigen::Index rank = 0;
    for (Eigen::Index i = 0; i < sv.size(); ++i) rank += sv(i) > 1e-12 * sv(0) && sv(i) > 0 ? 1 : 0;
    if (rank != m) {
      throw std::invalid_argument("place_poles: B: expected full column rank " + std::to_string(m) +
                                  ", got rank " + std::to_string(rank) + " (drop dependent inputs)");
    }
  }
  {
    cd mode;
    const double margin = pbh_margin(A, B, mode);
    const double tol = options.controllability_rtol * system_norm(A, B);
    if (!(margin > tol)) {
      std::ostringstream os;
      os << "place_poles: (A, B) is not controllable: the mode at lambda = " << mode.real()
         << (mode.imag() < 0 ? " - " : " + ") << std::abs(mode.imag())
         << "i cannot be moved (PBH: sigma_min([A - lambda I, B]) = " << margin << ", expected > " << tol << ")";
      throw std::invalid_argument(os.str());
    }
  }

  // -- poles: real ones, conjugate pairs, multiplicities -------------------
  std::vector<Group> groups;
  {
    std::vector<bool> used(static_cast<std::size_t>(n), false);
    Eigen::Index col = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (used[i]) continue;
      const cd p = poles(i);
      const bool is_real = std::abs(p.imag()) <= 1e-12 * std::max(1.0, std::abs(p));
      Group g;
      g.col = col;
      used[i] = true;
      if (is_real) {
        g.lambda = cd(p.real(), 0.0);
        col += 1;
      } else {
        // Its conjugate must be in the list.
        Eigen::Index j = -1;
        for (Eigen::Index k = 0; k < n && j < 0; ++k) {
          if (!used[k] && same_pole(poles(k), std::conj(p))) j = k;
        }
        if (j < 0) {
          std::ostringstream os;
          os << "place_poles: poles: complex poles must come in conjugate pairs; pole " << i << " = "
             << p.real() << (p.imag() < 0 ? " - " : " + ") << std::abs(p.imag()) << "i has no conjugate";
          throw std::invalid_argument(os.str());
        }
        used[j] = true;
        g.is_pair = true;
        g.lambda = p.imag() > 0 ? p : std::conj(p);
        col += 2;
      }
      for (const Group& h : groups) {
        if (h.is_pair == g.is_pair && same_pole(h.lambda, g.lambda)) ++g.occurrence;
      }
      if (g.occurrence + 1 > m) {
        std::ostringstream os;
        os << "place_poles: poles: pole " << p.real() << (p.imag() < 0 ? " - " : " + ") << std::abs(p.imag())
           << "i is repeated " << g.occurrence + 1 << " times; expected at most rank(B) = " << m;
        throw std::invalid_argument(os.str());
      }
      groups.push_back(g);
    }
  }

  // -- 1. B = [U0 U1] [Z; 0] -----------------------------------------------
  Eigen::HouseholderQR<MatrixXd> qrB(B);
  const MatrixXd U = qrB.householderQ() * MatrixXd::Identity(n, n);
  const MatrixXd U0 = U.leftCols(m);
  const MatrixXd U1t = U.rightCols(n - m).transpose();
  const MatrixXd Z = qrB.matrixQR().topLeftCorner(m, m).triangularView<Eigen::Upper>();
  const MatrixXd U1tA = U1t * A;

  // -- 2. admissible eigenvector subspaces S_j = ker(U1ᵀ (A − λ_j I)) ------
  for (Group& g : groups) {
    if (m == n) {
      g.S = MatrixXcd::Identity(n, n);
    } else if (!g.is_pair) {
      MatrixXd Mt = (U1tA - g.lambda.real() * U1t).transpose();  // n × (n − m)
      Eigen::HouseholderQR<MatrixXd> qr(Mt);
      const MatrixXd Q = qr.householderQ() * MatrixXd::Identity(n, n);
      g.S = Q.rightCols(m).cast<cd>();
    } else {
      MatrixXcd Mh = (U1tA.cast<cd>() - g.lambda * U1t.cast<cd>()).adjoint();
      Eigen::HouseholderQR<MatrixXcd> qr(Mh);
      const MatrixXcd Q = qr.householderQ() * MatrixXcd::Identity(n, n);
      g.S = Q.rightCols(m);
    }
  }

  // -- 3. initial X and KNV method-0 sweeps --------------------------------
  // X holds real vectors: a real pole's eigenvector, or Re x, Im x of a pair.
  MatrixXd X(n, n);
  auto set_pair = [&X](Eigen::Index col, VectorXcd x) {
    // Rotate the phase so that Re x ⟂ Im x: the best-conditioned real basis
    // of span{x, x̄} for this x.
    const cd xx = x.transpose() * x;
    x *= std::polar(1.0, -0.5 * std::arg(xx));
    X.col(col) = x.real();
    X.col(col + 1) = x.imag();
  };
  for (const Group& g : groups) {
    VectorXcd c = VectorXcd::Zero(m);
    if (m == n) {
      c(g.col) = 1.0;
      if (g.is_pair) c(g.col + 1) = cd(0.0, 1.0);
    } else if (g.occurrence == 0) {
      c.setConstant(1.0);
    } else {
      c(g.occurrence) = 1.0;
    }
    const VectorXcd x = g.S * c.normalized();
    if (g.is_pair) {
      set_pair(g.col, x);
    } else {
      X.col(g.col) = x.real();
    }
  }
  double det_prev = abs_det(X);
  int sweeps = 0;
  MatrixXcd J(2, 2);  // Im(a_1 ā_2) = aᴴ J a
  J << 0.0, cd(0.0, 0.5), cd(0.0, -0.5), 0.0;
  if (m < n) {
    for (; sweeps < options.max_sweeps; ++sweeps) {
      for (const Group& g : groups) {
        if (!g.is_pair) {
          // |det X| = |det R_C| |wᵀ x_j|, w the unit normal to the others.
          const MatrixXd w = complement(drop_columns(X, g.col, 1));
          const VectorXd v = g.S.real().transpose() * w.col(0);
          if (v.norm() < 1e-14) continue;
          X.col(g.col) = (g.S.real() * v).normalized();
        } else {
          // |det X| ∝ |det(Wᵀ [x x̄])| = 2 |Im(a_1 ā_2)|, a = Wᵀ S c, W the
          // real 2-D complement of the others: the extreme eigenvector of the
          // Hermitian form (Wᵀ S)ᴴ J (Wᵀ S) maximises it over unit c.
          const MatrixXd W = complement(drop_columns(X, g.col, 2));
          const MatrixXcd M = W.transpose().cast<cd>() * g.S;
          const MatrixXcd H = M.adjoint() * J * M;
          Eigen::SelfAdjointEigenSolver<MatrixXcd> es(H);
          const VectorXd& ev = es.eigenvalues();
          const Eigen::Index k = std::abs(ev(0)) >= std::abs(ev(ev.size() - 1)) ? 0 : ev.size() - 1;
          if (std::abs(ev(k)) < 1e-14) continue;
          set_pair(g.col, g.S * es.eigenvectors().col(k));
        }
      }
      const double det = abs_det(X);
      const bool converged = std::abs(det - det_prev) <= options.sweep_rtol * det;
      det_prev = det;
      if (converged) {
        ++sweeps;
        break;
      }
    }
  }

  // -- 4. A − B K = X Λ X⁻¹, K = Z⁻¹ U0ᵀ (A − X Λ X⁻¹) ------------------------
  MatrixXd Lambda = MatrixXd::Zero(n, n);
  for (const Group& g : groups) {
    const Eigen::Index c = g.col;
    Lambda(c, c) = g.lambda.real();
    if (g.is_pair) {
      // A [p q] = [p q] [a b; −b a] for x = p + i q, λ = a + i b.
      Lambda(c + 1, c + 1) = g.lambda.real();
      Lambda(c, c + 1) = g.lambda.imag();
      Lambda(c + 1, c) = -g.lambda.imag();
    }
  }
  const Eigen::ColPivHouseholderQR<MatrixXd> qrXt(X.transpose());
  const MatrixXd Acl = qrXt.solve((X * Lambda).transpose()).transpose();
  PolePlacementResult result;
  result.K = Z.triangularView<Eigen::Upper>().solve(U0.transpose() * (A - Acl));
  result.sweeps = sweeps;

  // κ₂ of the complex eigenvector matrix with unit columns.
  {
    MatrixXcd Xc(n, n);
    for (const Group& g : groups) {
      if (!g.is_pair) {
        Xc.col(g.col) = X.col(g.col).normalized().cast<cd>();
      } else {
        VectorXcd x = X.col(g.col).cast<cd>() + cd(0.0, 1.0) * X.col(g.col + 1).cast<cd>();
        x.normalize();
        Xc.col(g.col) = x;
        Xc.col(g.col + 1) = x.conjugate();
      }
    }
    const VectorXd sv = Eigen::JacobiSVD<MatrixXcd>(Xc).singularValues();
    result.eigenvector_condition = sv(n - 1) > 0 ? sv(0) / sv(n - 1) : std::numeric_limits<double>::infinity();
  }

  // -- verification: eig(A − B K) against the request ----------------------
  if (!result.K.allFinite()) throw std::runtime_error("place_poles: the gain is not finite");
  Eigen::EigenSolver<MatrixXd> es(A - B * result.K, /*computeEigenvectors=*/false);
  if (es.info() != Eigen::Success) throw std::runtime_error("place_poles: eigenvalues of A - B K did not converge");
  const VectorXcd eig = es.eigenvalues();
  std::vector<bool> taken(static_cast<std::size_t>(n), false);
  result.achieved_poles.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Index best = -1;
    for (Eigen::Index k = 0; k < n; ++k) {
      if (taken[k]) continue;
      if (best < 0 || std::abs(eig(k) - poles(i)) < std::abs(eig(best) - poles(i))) best = k;
    }
    taken[best] = true;
    result.achieved_poles(i) = eig(best);
    result.max_relative_error = std::max(result.max_relative_error,
                                         std::abs(eig(best) - poles(i)) / std::max(1.0, std::abs(poles(i))));
  }
  if (!(result.max_relative_error <= options.verify_rtol)) {
    std::ostringstream os;
    os << "place_poles: the closed-loop poles miss the request by " << result.max_relative_error
       << " (relative), expected <= " << options.verify_rtol << "; eigenvector condition number "
       << result.eigenvector_condition << " (the request is numerically ill-posed)";
    throw std::runtime_error(os.str());
  }
  return result;
}

}  // namespace skinwbc::balance
