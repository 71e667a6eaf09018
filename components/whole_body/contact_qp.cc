#include "components/whole_body/contact_qp.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace skinwbc::whole_body {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

void check_size(const char* field, Eigen::Index got, Eigen::Index expected) {
  if (got != expected) {
    throw std::invalid_argument(std::string(field) + ": expected size " + std::to_string(expected) +
                                ", got " + std::to_string(got));
  }
}

void check_positive(const char* field, double v) {
  if (!(v > 0) || !std::isfinite(v)) {
    throw std::invalid_argument(std::string(field) + ": expected a finite value > 0, got " + std::to_string(v));
  }
}

}  // namespace

const char* to_string(QpStatus status) {
  switch (status) {
    case QpStatus::kOptimal: return "optimal";
    case QpStatus::kInfeasible: return "infeasible";
    case QpStatus::kIterationLimit: return "iteration limit";
    case QpStatus::kNotConvex: return "Hessian not positive definite";
    case QpStatus::kNonFiniteInput: return "non-finite input";
  }
  return "unknown";
}

// -- Goldfarb–Idnani dual active-set method -----------------------------------
//
// Invariants (Goldfarb & Idnani 1983, sec. 3): H = L Lᵀ, J = L⁻ᵀ Q with Q
// orthogonal, and Jᵀ N = [R; 0] for the q active normals N (n × q), R upper
// triangular. Then H⁻¹ = J Jᵀ, the primal step direction of a new normal n⁺
// is z = J₂ J₂ᵀ n⁺ (J₂ = last n − q columns of J) and the dual one is
// r = R⁻¹ J₁ᵀ n⁺. Adding a constraint appends d = Jᵀ n⁺ to R after a
// Householder reflection zeroes d's tail; dropping one removes a column of R
// and restores its triangle with Givens rotations — both applied to J's
// columns too.

GoldfarbIdnaniQp::GoldfarbIdnaniQp(int n, int max_constraints, QpOptions options)
    : n_(n), p_max_(max_constraints), options_(options) {
  if (n < 1) throw std::invalid_argument("QP size n: expected >= 1, got " + std::to_string(n));
  if (max_constraints < 0) {
    throw std::invalid_argument("max_constraints: expected >= 0, got " + std::to_string(max_constraints));
  }
  if (options.max_iterations < 1) {
    throw std::invalid_argument("QpOptions::max_iterations: expected >= 1, got " +
                                std::to_string(options.max_iterations));
  }
  if (!(options.feasibility_tolerance >= 0)) {
    throw std::invalid_argument("QpOptions::feasibility_tolerance: expected >= 0");
  }
  llt_ = Eigen::LLT<Eigen::MatrixXd>(n);
  j_.setZero(n, n);
  r_.setZero(n, n);
  d_.setZero(n);
  z_.setZero(n);
  rr_.setZero(n);
  u_.setZero(n);
  np_.setZero(n);
  hh_.setZero(n);
  work_.setZero(n);
  col_.setZero(n);
  s_.setZero(std::max(max_constraints, 1));
  row_norm_.setZero(std::max(max_constraints, 1));
  active_.reserve(static_cast<std::size_t>(n));
  warm_.reserve(static_cast<std::size_t>(n));
  is_active_.assign(static_cast<std::size_t>(std::max(max_constraints, 1)), 0);
  in_warm_.assign(static_cast<std::size_t>(std::max(max_constraints, 1)), 0);
}

bool GoldfarbIdnaniQp::add_constraint() {
  // One Householder reflection Q₂ with Q₂ d₂ = β e₁ (d₂ = d(q .. n−1)),
  // applied to J's last n − q columns so that d = Jᵀ n⁺ stays true.
  const int rest = n_ - q_;
  if (rest > 1) {
    auto essential = hh_.head(rest - 1);
    double tau = 0.0, beta = 0.0;
    d_.tail(rest).makeHouseholder(essential, tau, beta);
    j_.rightCols(rest).applyHouseholderOnTheRight(essential, tau, work_.data());
    d_(q_) = beta;
    d_.tail(rest - 1).setZero();
  }
  if (std::abs(d_(q_)) <= std::numeric_limits<double>::min()) return false;
  r_.col(q_).head(q_ + 1) = d_.head(q_ + 1);
  r_.col(q_).tail(n_ - q_ - 1).setZero();
  ++q_;
  return true;
}

void GoldfarbIdnaniQp::drop_constraint(int k) {
  is_active_[static_cast<std::size_t>(active_[static_cast<std::size_t>(k)])] = 0;
  for (int c = k; c < q_ - 1; ++c) {
    r_.col(c).head(q_) = r_.col(c + 1).head(q_);
    u_(c) = u_(c + 1);
    active_[static_cast<std::size_t>(c)] = active_[static_cast<std::size_t>(c + 1)];
  }
  active_.pop_back();
  r_.col(q_ - 1).setZero();
  // R is now upper Hessenberg from column k: rotate rows (j, j+1) to zero R(j+1, j).
  for (int j = k; j < q_ - 1; ++j) {
    const double a = r_(j, j), b = r_(j + 1, j);
    if (b == 0.0) continue;
    const double h = std::hypot(a, b);
    const double c = a / h, s = b / h;
    for (int col = j; col < q_ - 1; ++col) {
      const double t1 = r_(j, col), t2 = r_(j + 1, col);
      r_(j, col) = c * t1 + s * t2;
      r_(j + 1, col) = -s * t1 + c * t2;
    }
    r_(j + 1, j) = 0.0;
    col_ = c * j_.col(j) + s * j_.col(j + 1);
    j_.col(j + 1) = -s * j_.col(j) + c * j_.col(j + 1);
    j_.col(j) = col_;
  }
  --q_;
}

QpResult GoldfarbIdnaniQp::solve(const Eigen::Ref<const Eigen::MatrixXd>& hessian,
                                 const Eigen::Ref<const Eigen::VectorXd>& gradient,
                                 const Eigen::Ref<const Eigen::MatrixXd>& a, const Eigen::Ref<const Eigen::VectorXd>& b,
                                 Eigen::Ref<Eigen::VectorXd> x) {
  check_size("hessian rows", hessian.rows(), n_);
  check_size("hessian cols", hessian.cols(), n_);
  check_size("gradient", gradient.size(), n_);
  check_size("constraint matrix cols", a.cols(), n_);
  if (a.rows() > p_max_) {
    throw std::invalid_argument("constraint matrix rows: expected <= " + std::to_string(p_max_) + ", got " +
                                std::to_string(a.rows()));
  }
  check_size("constraint bound", b.size(), a.rows());
  check_size("x", x.size(), n_);
  const int p = static_cast<int>(a.rows());
  QpResult result;
  active_.clear();
  q_ = 0;
  std::fill(is_active_.begin(), is_active_.end(), 0);
  if (!hessian.allFinite() || !gradient.allFinite() || !a.allFinite() || !b.allFinite()) {
    result.status = QpStatus::kNonFiniteInput;
    x.setZero();
    return result;
  }
  llt_.compute(hessian);
  if (llt_.info() != Eigen::Success) {
    result.status = QpStatus::kNotConvex;
    x.setZero();
    return result;
  }
  // Start: J = L⁻ᵀ, x = −H⁻¹ g (the unconstrained minimum), no active set.
  j_.setIdentity();
  llt_.matrixU().solveInPlace(j_);
  x = -gradient;
  llt_.solveInPlace(x);
  for (int i = 0; i < p; ++i) {
    const double nrm = a.row(i).norm();
    row_norm_(i) = nrm > 0 ? nrm : 1.0;
  }
  std::fill(in_warm_.begin(), in_warm_.end(), 0);
  if (options_.warm_start) {
    for (int i : warm_) {
      if (i < p) in_warm_[static_cast<std::size_t>(i)] = 1;
    }
  }
  const double tol = options_.feasibility_tolerance;

  for (;;) {
    // Step 1: the most violated constraint (scaled by its normal's length),
    // preferring those active at the previous solve.
    s_.head(p).noalias() = a * x;
    s_.head(p) -= b;
    int chosen = -1;
    double worst = -tol;
    for (int pass = options_.warm_start ? 0 : 1; pass < 2 && chosen < 0; ++pass) {
      for (int i = 0; i < p; ++i) {
        if (is_active_[static_cast<std::size_t>(i)]) continue;
        if (pass == 0 && !in_warm_[static_cast<std::size_t>(i)]) continue;
        const double v = s_(i) / row_norm_(i);
        if (v < worst) {
          worst = v;
          chosen = i;
        }
      }
    }
    if (chosen < 0) break;  // all satisfied: optimal
    double u_plus = 0.0;
    np_ = a.row(chosen).transpose();

    // Step 2: move x (primal) and the multipliers (dual) until `chosen` is
    // satisfied, dropping active constraints whose multiplier reaches zero.
    for (;;) {
      if (++result.iterations > options_.max_iterations) {
        result.status = QpStatus::kIterationLimit;
        warm_.assign(active_.begin(), active_.end());
        result.active = q_;
        return result;
      }
      d_.setZero();  // d = Jᵀ n⁺ over the non-zeros of n⁺
      for (int k = 0; k < n_; ++k) {
        if (np_(k) != 0.0) d_.noalias() += np_(k) * j_.row(k).transpose();
      }
      z_.noalias() = j_.rightCols(n_ - q_) * d_.tail(n_ - q_);
      if (q_ > 0) {
        auto rq = rr_.head(q_);
        rq = d_.head(q_);
        r_.topLeftCorner(q_, q_).triangularView<Eigen::Upper>().solveInPlace(rq);
      }
      // Partial (dual) step length t1: first active multiplier to hit zero.
      double t1 = kInf;
      int k_drop = -1;
      for (int j = 0; j < q_; ++j) {
        if (rr_(j) > 0.0) {
          const double ratio = u_(j) / rr_(j);
          if (ratio < t1) {
            t1 = ratio;
            k_drop = j;
          }
        }
      }
      // Full (primal) step length t2: makes `chosen` active. zᵀ n⁺ = ‖d₂‖².
      const double dz = d_.tail(n_ - q_).squaredNorm();
      const bool dependent = dz <= 1e-20 * d_.squaredNorm();
      const double violation = np_.dot(x) - b(chosen);
      const double t2 = dependent ? kInf : -violation / dz;
      const double t = std::min(t1, t2);
      if (t == kInf) {  // no step can satisfy it: the constraints are infeasible
        result.status = QpStatus::kInfeasible;
        warm_.clear();
        result.active = q_;
        return result;
      }
      if (t2 == kInf) {  // dual step only: shift weight to `chosen`, drop k
        for (int j = 0; j < q_; ++j) u_(j) -= t * rr_(j);
        u_plus += t;
        drop_constraint(k_drop);
        continue;
      }
      x.noalias() += t * z_;
      for (int j = 0; j < q_; ++j) u_(j) -= t * rr_(j);
      u_plus += t;
      if (t2 <= t1) {  // full step: `chosen` joins the active set
        if (!add_constraint()) {
          result.status = QpStatus::kInfeasible;
          warm_.clear();
          result.active = q_;
          return result;
        }
        u_(q_ - 1) = u_plus;
        active_.push_back(chosen);
        is_active_[static_cast<std::size_t>(chosen)] = 1;
        break;
      }
      drop_constraint(k_drop);  // partial step, then try `chosen` again
    }
  }
  warm_.assign(active_.begin(), active_.end());
  result.status = QpStatus::kOptimal;
  result.active = q_;
  z_.noalias() = hessian * x;
  result.objective = 0.5 * x.dot(z_) + gradient.dot(x);
  if (!x.allFinite()) {
    result.status = QpStatus::kNonFiniteInput;
    x.setZero();
  }
  return result;
}

// -- ContactQp -------------------------------------------------------------------

ContactQp::ContactQp(int nj, int n_contacts, WboOptions wbo_options, ContactQpOptions options)
    : nj_(nj),
      nc_(n_contacts),
      options_(std::move(options)),
      wbo_(nj, n_contacts, std::move(wbo_options)),
      qp_(nj + 6 * n_contacts, 11 * n_contacts + (options_.torque_limit.size() > 0 ? 2 * nj : 0), options_.qp) {
  check_positive("mu", options_.mu);
  check_positive("sole_half_length_x", options_.sole_half_length_x);
  check_positive("sole_half_length_y", options_.sole_half_length_y);
  if (!(options_.min_normal_force >= 0) || !std::isfinite(options_.min_normal_force)) {
    throw std::invalid_argument("min_normal_force: expected a finite value >= 0, got " +
                                std::to_string(options_.min_normal_force));
  }
  if (!std::isfinite(options_.yaw_coefficient)) throw std::invalid_argument("yaw_coefficient: expected finite");
  if (options_.torque_limit.size() > 0) {
    check_size("torque_limit", options_.torque_limit.size(), nj);
    for (int j = 0; j < nj; ++j) check_positive("torque_limit[j]", options_.torque_limit(j));
  }
  yaw_.setZero(nc_);
  const int rows = 11 * nc_ + (options_.torque_limit.size() > 0 ? 2 * nj_ : 0);
  a_.setZero(rows, wbo_.nx());
  b_.setZero(rows);
  x_.setZero(wbo_.nx());
  build_constraints();
}

void ContactQp::set_foot_yaw(const Eigen::Ref<const Eigen::VectorXd>& yaw) {
  check_size("foot yaw", yaw.size(), nc_);
  if (!yaw.allFinite()) throw std::invalid_argument("foot yaw: expected finite values, got NaN/Inf");
  yaw_ = yaw;
  build_constraints();
}

void ContactQp::build_constraints() {
  a_.setZero();
  b_.setZero();
  const double mu_in = options_.mu / std::sqrt(2.0);  // pyramid inscribed in the cone
  const double lx = options_.sole_half_length_x, ly = options_.sole_half_length_y;
  const double k_yaw = options_.yaw_coefficient >= 0 ? options_.yaw_coefficient : mu_in * std::min(lx, ly);
  int row = 0;
  for (int i = 0; i < nc_; ++i) {
    const int o = nj_ + 6 * i;  // [F (3); N (3)] of contact i in x
    const double c = std::cos(yaw_(i)), s = std::sin(yaw_(i));
    // Foot-frame x and y components: v'_x = c v_x + s v_y, v'_y = −s v_x + c v_y.
    const Eigen::RowVector2d ex(c, s), ey(-s, c);
    a_(row, o + 2) = 1.0;  // F_z ≥ f_min
    b_(row++) = options_.min_normal_force;
    for (const double sign : {1.0, -1.0}) {
      a_(row, o + 2) = mu_in;  // μ' F_z ∓ F'_x ≥ 0
      a_.block<1, 2>(row++, o) = -sign * ex;
      a_(row, o + 2) = mu_in;  // μ' F_z ∓ F'_y ≥ 0
      a_.block<1, 2>(row++, o) = -sign * ey;
      a_(row, o + 2) = lx;     // lx F_z ∓ N'_y ≥ 0   (COP x within ±lx)
      a_.block<1, 2>(row++, o + 3) = -sign * ey;
      a_(row, o + 2) = ly;     // ly F_z ∓ N'_x ≥ 0   (COP y within ±ly)
      a_.block<1, 2>(row++, o + 3) = -sign * ex;
      a_(row, o + 2) = k_yaw;  // k_yaw F_z ∓ N_z ≥ 0
      a_(row++, o + 5) = -sign;
    }
  }
  if (options_.torque_limit.size() > 0) {
    for (int j = 0; j < nj_; ++j) {
      a_(row, j) = -1.0;  // −τ_j ≥ −τ_max
      b_(row++) = -options_.torque_limit(j);
      a_(row, j) = 1.0;   // τ_j ≥ −τ_max
      b_(row++) = -options_.torque_limit(j);
    }
  }
}

WboStatus ContactQp::solve(const WboInput& in, WboOutput& out) {
  wbo_.check_sizes(out);
  out.qp_iterations = 0;
  out.active_constraints = 0;
  WboStatus status = wbo_.prepare(in);
  if (status != WboStatus::kOk) return wbo_.fail(status, in, out);
  const WboQuadratic& quad = wbo_.quadratic();
  last_ = qp_.solve(quad.hessian, quad.gradient, a_, b_, x_);
  switch (last_.status) {
    case QpStatus::kOptimal: status = wbo_.finish(x_, out); break;
    case QpStatus::kInfeasible: status = WboStatus::kQpInfeasible; break;
    case QpStatus::kIterationLimit: status = WboStatus::kQpIterationLimit; break;
    case QpStatus::kNotConvex: status = WboStatus::kFactorizationFailed; break;
    case QpStatus::kNonFiniteInput: status = WboStatus::kNonFiniteInput; break;
  }
  if (status != WboStatus::kOk) wbo_.fail(status, in, out);
  out.qp_iterations = last_.iterations;
  out.active_constraints = last_.active;
  return status;
}

}  // namespace skinwbc::whole_body
