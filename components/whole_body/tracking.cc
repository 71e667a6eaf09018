#include "components/whole_body/tracking.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace skinwbc::whole_body {
namespace {

void check_size(const char* field, Eigen::Index got, Eigen::Index expected) {
  if (got != expected) {
    throw std::invalid_argument(std::string(field) + ": expected size " + std::to_string(expected) +
                                ", got " + std::to_string(got));
  }
}

template <typename Derived>
void check_finite(const char* field, const Eigen::MatrixBase<Derived>& v) {
  if (!v.allFinite()) throw std::invalid_argument(std::string(field) + ": expected finite values, got NaN/Inf");
}

void check_unit(const char* field, const Eigen::Quaterniond& q) {
  const double n = q.coeffs().norm();
  if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-6) {
    throw std::invalid_argument(std::string(field) + ": expected a unit quaternion, got norm " +
                                std::to_string(n));
  }
}

}  // namespace

TrackingGains TrackingGains::yamane(int nj) {
  if (nj < 0) throw std::invalid_argument("nj: expected >= 0, got " + std::to_string(nj));
  TrackingGains g;
  g.kp = Eigen::VectorXd::Constant(6 + nj, 7.0);
  g.kd = Eigen::VectorXd::Constant(6 + nj, 0.2);
  g.kp.segment<3>(3).setConstant(3.0);  // root position (u's entries 3..5)
  g.kd.segment<3>(3).setConstant(0.5);
  return g;
}

Eigen::Vector3d orientation_error(const Eigen::Quaterniond& reference, const Eigen::Quaterniond& current) {
  Eigen::Quaterniond d = reference * current.conjugate();  // R_ref Rᵀ, world frame
  if (d.w() < 0) d.coeffs() = -d.coeffs();                  // shortest way round
  const double s = d.vec().norm();
  if (s < 1e-12) return 2.0 * d.vec();  // first order: angle·axis ≈ 2 q_vec
  const double angle = 2.0 * std::atan2(s, d.w());
  return (angle / s) * d.vec();
}

void desired_accelerations(const TrackingGains& gains, const FloatingBaseReference& reference,
                           const FloatingBaseState& current, Eigen::Ref<Eigen::VectorXd> qdd_hat) {
  const Eigen::Index nu = qdd_hat.size();
  if (nu < 6) check_size("qdd_hat", nu, 6);
  const Eigen::Index nj = nu - 6;
  check_size("gains.kp", gains.kp.size(), nu);
  check_size("gains.kd", gains.kd.size(), nu);
  check_size("reference.state.joint_positions", reference.state.joint_positions.size(), nj);
  check_size("reference.state.velocity", reference.state.velocity.size(), nu);
  check_size("reference.acceleration", reference.acceleration.size(), nu);
  check_size("current.joint_positions", current.joint_positions.size(), nj);
  check_size("current.velocity", current.velocity.size(), nu);
  check_unit("reference.state.base_orientation", reference.state.base_orientation);
  check_unit("current.base_orientation", current.base_orientation);
  check_finite("reference.state.base_position", reference.state.base_position);
  check_finite("reference.state.joint_positions", reference.state.joint_positions);
  check_finite("reference.state.velocity", reference.state.velocity);
  check_finite("reference.acceleration", reference.acceleration);
  check_finite("current.base_position", current.base_position);
  check_finite("current.joint_positions", current.joint_positions);
  check_finite("current.velocity", current.velocity);
  check_finite("gains.kp", gains.kp);
  check_finite("gains.kd", gains.kd);

  // Yamane eq. (1): q̈̂ = q̈_ref + k_d (q̇_ref − q̇) + k_p (q_ref − q), position
  // error in u's layout (orientation as a world-frame rotation vector).
  qdd_hat = reference.acceleration +
            gains.kd.cwiseProduct(reference.state.velocity - current.velocity);
  qdd_hat.head<3>() += gains.kp.head<3>().cwiseProduct(
      orientation_error(reference.state.base_orientation, current.base_orientation));
  qdd_hat.segment<3>(3) += gains.kp.segment<3>(3).cwiseProduct(
      reference.state.base_position - current.base_position);
  qdd_hat.tail(nj) += gains.kp.tail(nj).cwiseProduct(
      reference.state.joint_positions - current.joint_positions);
}

ContactConsistency::ContactConsistency(int nu, int m, ContactConsistencyOptions options)
    : nu_(nu), m_(m), options_(options) {
  if (nu <= 0) throw std::invalid_argument("nu: expected > 0, got " + std::to_string(nu));
  if (m <= 0 || m > nu) {
    throw std::invalid_argument("m (contact rows): expected 1.." + std::to_string(nu) + ", got " +
                                std::to_string(m));
  }
  if (!(options.rank_tolerance >= 0) || !(options.damping >= 0)) {
    throw std::invalid_argument("ContactConsistencyOptions: expected rank_tolerance >= 0 and damping >= 0");
  }
  gram_.setZero(m, m);
  eig_ = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m);
  r_.setZero(m);
  y_.setZero(m);
  tmp_.setZero(m);
}

ContactConsistencyReport ContactConsistency::apply(const Eigen::Ref<const Eigen::MatrixXd>& contact_jacobian,
                                                   const Eigen::Ref<const Eigen::VectorXd>& contact_jdot_u,
                                                   const Eigen::Ref<const Eigen::VectorXd>& qdd_hat,
                                                   Eigen::Ref<Eigen::VectorXd> qdd_hat_prime) {
  check_size("contact_jacobian rows", contact_jacobian.rows(), m_);
  check_size("contact_jacobian cols", contact_jacobian.cols(), nu_);
  check_size("contact_jdot_u", contact_jdot_u.size(), m_);
  check_size("qdd_hat", qdd_hat.size(), nu_);
  check_size("qdd_hat_prime", qdd_hat_prime.size(), nu_);
  ContactConsistencyReport report;
  if (!contact_jacobian.allFinite() || !contact_jdot_u.allFinite() || !qdd_hat.allFinite()) {
    report.status = ContactConsistencyStatus::kNonFinite;
    if (qdd_hat.allFinite()) {
      qdd_hat_prime = qdd_hat;
    } else {
      qdd_hat_prime.setZero();
    }
    return report;
  }
  // r = −(J_c q̈̂ + J̇_c u): the contact acceleration eq. (2) must cancel.
  r_.noalias() = -contact_jacobian * qdd_hat;
  r_ -= contact_jdot_u;
  gram_.noalias() = contact_jacobian * contact_jacobian.transpose();
  eig_.compute(gram_);
  if (eig_.info() != Eigen::Success) {
    report.status = ContactConsistencyStatus::kSingular;
    qdd_hat_prime = qdd_hat;
    report.residual = r_.norm();
    return report;
  }
  const auto& e = eig_.eigenvalues();  // ascending, σ_k² of J_c
  const double e_max = std::max(e(m_ - 1), 0.0);
  report.sigma_max = std::sqrt(e_max);
  report.sigma_min = std::sqrt(std::max(e(0), 0.0));
  const double cut = options_.rank_tolerance * report.sigma_max;
  const double cut2 = cut * cut;
  const double lambda2 = options_.damping * options_.damping;
  // Δq̈ = J_cᵀ V diag(1/(σ_k² + λ²)) Vᵀ r over the kept σ_k: the minimum-norm
  // (least-squares) solution of J_c Δq̈ = r.
  tmp_.noalias() = eig_.eigenvectors().transpose() * r_;
  int rank = 0;
  for (int k = 0; k < m_; ++k) {
    if (e(k) > cut2 && e(k) > 0.0) {
      tmp_(k) /= (e(k) + lambda2);
      ++rank;
    } else {
      tmp_(k) = 0.0;
    }
  }
  y_.noalias() = eig_.eigenvectors() * tmp_;
  qdd_hat_prime = qdd_hat;
  qdd_hat_prime.noalias() += contact_jacobian.transpose() * y_;
  report.rank = rank;
  if (rank < m_) report.status = ContactConsistencyStatus::kSingular;
  // Residual J_c q̈̂' + J̇_c u = J_c Δq̈ − r.
  tmp_.noalias() = contact_jacobian * qdd_hat_prime;
  tmp_ += contact_jdot_u;
  report.residual = tmp_.norm();
  if (!qdd_hat_prime.allFinite()) {  // cannot happen with finite inputs; belt and braces
    report.status = ContactConsistencyStatus::kNonFinite;
    qdd_hat_prime = qdd_hat;
  }
  return report;
}

}  // namespace skinwbc::whole_body
