#include "components/whole_body/floating_base_wbo.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace skinwbc::whole_body {
namespace {

void check_size(const char* field, Eigen::Index got, Eigen::Index expected) {
  if (got != expected) {
    throw std::invalid_argument(std::string(field) + ": expected size " + std::to_string(expected) +
                                ", got " + std::to_string(got));
  }
}

void check_shape(const char* field, Eigen::Index rows, Eigen::Index cols, Eigen::Index expected_rows,
                 Eigen::Index expected_cols) {
  if (rows != expected_rows || cols != expected_cols) {
    throw std::invalid_argument(std::string(field) + ": expected " + std::to_string(expected_rows) + " x " +
                                std::to_string(expected_cols) + ", got " + std::to_string(rows) + " x " +
                                std::to_string(cols));
  }
}

void check_weight(const char* field, double w) {
  if (!(w >= 0.0) || !std::isfinite(w)) {
    throw std::invalid_argument(std::string(field) + ": expected a finite value >= 0, got " + std::to_string(w));
  }
}

}  // namespace

const char* to_string(WboStatus status) {
  switch (status) {
    case WboStatus::kOk: return "ok";
    case WboStatus::kNonFiniteInput: return "non-finite input";
    case WboStatus::kMassMatrixNotPd: return "mass matrix not positive definite";
    case WboStatus::kSingularJacobian: return "singular contact Jacobian";
    case WboStatus::kFactorizationFailed: return "factorisation failed";
    case WboStatus::kQpInfeasible: return "QP infeasible";
    case WboStatus::kQpIterationLimit: return "QP iteration limit";
  }
  return "unknown";
}

// -- eq. (17) -----------------------------------------------------------------

ContactForceIntegrator::ContactForceIntegrator(int n_contacts, double k_i) : k_i_(k_i) {
  if (n_contacts < 1) throw std::invalid_argument("n_contacts: expected >= 1, got " + std::to_string(n_contacts));
  check_weight("k_i", k_i);
  integral_.setZero(6 * n_contacts);
  delta_f_.setZero(6 * n_contacts);
}

bool ContactForceIntegrator::update(const Eigen::Ref<const Eigen::VectorXd>& error, double dt) {
  check_size("force error (f_act - f_opt)", error.size(), integral_.size());
  if (dt < 0) throw std::invalid_argument("dt: expected >= 0, got " + std::to_string(dt));
  if (!std::isfinite(dt) || !error.allFinite()) return false;
  // Yamane eq. (17), sec. IV-C: only f_z and the horizontal moments of each foot.
  for (Eigen::Index i = 0; i < integral_.size(); ++i) {
    if (is_fed_back(static_cast<int>(i % 6))) integral_(i) += error(i) * dt;
  }
  delta_f_ = k_i_ * integral_;
  return true;
}

// -- sec. V-A hand-over ---------------------------------------------------------

PostureBlend::PostureBlend(double blend_time) : blend_time_(blend_time) {
  if (!(blend_time > 0) || !std::isfinite(blend_time)) {
    throw std::invalid_argument("blend_time: expected > 0 s, got " + std::to_string(blend_time));
  }
}

double PostureBlend::weight(double t) const {
  if (!(t > 0)) return 0.0;  // also NaN: stay on the posture controller
  const double x = std::min(t / blend_time_, 1.0);
  return x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
}

void PostureBlend::blend(double t, const Eigen::Ref<const Eigen::VectorXd>& tau_pd,
                         const Eigen::Ref<const Eigen::VectorXd>& tau_opt, Eigen::Ref<Eigen::VectorXd> out) const {
  check_size("tau_opt", tau_opt.size(), tau_pd.size());
  check_size("out", out.size(), tau_pd.size());
  if (!tau_opt.allFinite() || std::isnan(t)) {
    out = tau_pd;
    return;
  }
  const double s = weight(t);
  out = (1.0 - s) * tau_pd + s * tau_opt;
}

// -- the posture PD's inertia -----------------------------------------------------

JointEffectiveInertia::JointEffectiveInertia(int nu)
    : nu_(nu), llt_(nu > 6 ? nu : 7), unit_(nu > 6 ? nu : 7), inertia_(nu > 6 ? nu - 6 : 1) {
  if (nu <= 6) throw std::invalid_argument("JointEffectiveInertia: expected nu > 6, got " + std::to_string(nu));
}

bool JointEffectiveInertia::compute(const Eigen::Ref<const Eigen::MatrixXd>& mass_matrix,
                                    Eigen::Ref<Eigen::VectorXd> out) {
  check_size("mass_matrix rows", mass_matrix.rows(), nu_);
  check_size("mass_matrix cols", mass_matrix.cols(), nu_);
  check_size("out", out.size(), nu_ - 6);
  if (!mass_matrix.allFinite()) return false;
  llt_.compute(mass_matrix);
  if (llt_.info() != Eigen::Success) return false;
  // (M⁻¹)_uu = e_uᵀ L⁻ᵀ L⁻¹ e_u = |L⁻¹ e_u|² with M = L Lᵀ.
  for (int j = 0; j < nu_ - 6; ++j) {
    unit_.setZero();
    unit_[6 + j] = 1.0;
    llt_.matrixL().solveInPlace(unit_);
    const double inv = unit_.squaredNorm();
    if (!(inv > 0) || !std::isfinite(inv)) return false;
    inertia_[j] = 1.0 / inv;
  }
  out = inertia_;
  return true;
}

// -- P_i = C T_i ------------------------------------------------------------------

void moment_about_point_block(const Eigen::Vector3d& r_i, const Eigen::Vector2d& point, double z_ground,
                              Eigen::Ref<Eigen::Matrix<double, 2, 6>> block) {
  // Moment about p of [F; N about r_i]: N + (r_i − p) × F — eqs. (7), (8),
  // (16) with the sign of the F_z entries as the moment about p requires.
  const Eigen::Vector3d d(r_i.x() - point.x(), r_i.y() - point.y(), r_i.z() - z_ground);
  block << 0.0, -d.z(), d.y(), 1.0, 0.0, 0.0,  //
      d.z(), 0.0, -d.x(), 0.0, 1.0, 0.0;
}

// -- FloatingBaseWbo ------------------------------------------------------------

FloatingBaseWbo::FloatingBaseWbo(int nj, int n_contacts, Options options)
    : nj_(nj),
      nc_(n_contacts),
      nu_(6 + nj),
      m_(6 * n_contacts),
      nx_(nj + 6 * n_contacts),
      options_(std::move(options)),
      integrator_(std::max(n_contacts, 1), options_.k_i) {
  if (nj < 1) throw std::invalid_argument("nj: expected >= 1, got " + std::to_string(nj));
  if (n_contacts < 1) throw std::invalid_argument("n_contacts: expected >= 1, got " + std::to_string(n_contacts));
  check_weight("w_b[0]", options_.w_b(0));
  check_weight("w_b[1]", options_.w_b(1));
  check_weight("w_q", options_.w_q);
  check_weight("w_p", options_.w_p);
  check_weight("regularization", options_.regularization);
  check_weight("jacobian_rank_tolerance", options_.jacobian_rank_tolerance);
  if (!(options_.mass_diagonal_scale > 0) || !std::isfinite(options_.mass_diagonal_scale)) {
    throw std::invalid_argument("mass_diagonal_scale: expected > 0, got " +
                                std::to_string(options_.mass_diagonal_scale));
  }
  if (!std::isfinite(options_.ground_height)) throw std::invalid_argument("ground_height: expected finite");
  if (options_.w_q_per_dof.size() != 0) {
    check_size("w_q_per_dof", options_.w_q_per_dof.size(), nu_);
    for (Eigen::Index i = 0; i < nu_; ++i) check_weight("w_q_per_dof[i]", options_.w_q_per_dof(i));
    w_q_ = options_.w_q_per_dof;
  } else {
    w_q_ = Eigen::VectorXd::Constant(nu_, options_.w_q);
  }
  sqrt_w_q_ = w_q_.cwiseSqrt();
  f_opt_prev_.setZero(m_);

  m_scaled_.setZero(nu_, nu_);
  llt_m_ = Eigen::LLT<Eigen::MatrixXd>(nu_);
  y_.setZero(nu_, nx_);
  yw_.setZero(nu_, nx_);
  a_.setZero(nu_);
  b_.setZero(nu_);
  t_.setZero(nu_);
  p_.setZero(2, m_);
  pf_.setZero(2 * nc_, m_);
  gram_.setZero(m_, m_);
  ldlt_gram_ = Eigen::LDLT<Eigen::MatrixXd>(m_);
  llt_h_ = Eigen::LLT<Eigen::MatrixXd>(nx_);
  x_.setZero(nx_);
  qdd_err_.setZero(nu_);
  err_.setZero(m_);
  pw_.setZero(2, m_);
  t6_.setZero(6, m_);
  tt_.setZero(6, 6);
  llt6_ = Eigen::LLT<Eigen::MatrixXd>(6);
  x6_.setZero(6, m_);
  internal_.setZero(m_, m_);
  quad_.hessian.setZero(nx_, nx_);
  quad_.gradient.setZero(nx_);
}

WboInput FloatingBaseWbo::make_input() const {
  WboInput in;
  in.mass_matrix = Eigen::MatrixXd::Identity(nu_, nu_);
  in.bias.setZero(nu_);
  in.external_force.setZero(nu_);
  in.contact_jacobian.setZero(m_, nu_);
  in.contact_points.setZero(3, nc_);
  in.initial_cops.setZero(2, nc_);
  in.desired_acceleration.setZero(nu_);
  in.measured_wrenches.setZero(m_);
  in.fallback_torque.setZero(nj_);
  return in;
}

WboOutput FloatingBaseWbo::make_output() const {
  WboOutput out;
  out.joint_torque.setZero(nj_);
  out.contact_wrenches.setZero(m_);
  out.acceleration.setZero(nu_);
  out.delta_f.setZero(m_);
  return out;
}

void FloatingBaseWbo::check_sizes(const WboInput& in) const {
  check_shape("mass_matrix", in.mass_matrix.rows(), in.mass_matrix.cols(), nu_, nu_);
  check_size("bias", in.bias.size(), nu_);
  check_size("external_force", in.external_force.size(), nu_);
  check_shape("contact_jacobian", in.contact_jacobian.rows(), in.contact_jacobian.cols(), m_, nu_);
  check_shape("contact_points", in.contact_points.rows(), in.contact_points.cols(), 3, nc_);
  check_shape("initial_cops", in.initial_cops.rows(), in.initial_cops.cols(), 2, nc_);
  check_size("desired_acceleration", in.desired_acceleration.size(), nu_);
  check_size("measured_wrenches", in.measured_wrenches.size(), m_);
  check_size("fallback_torque", in.fallback_torque.size(), nj_);
  if (in.dt < 0) throw std::invalid_argument("dt: expected >= 0, got " + std::to_string(in.dt));
}

void FloatingBaseWbo::check_sizes(const WboOutput& out) const {
  check_size("out.joint_torque", out.joint_torque.size(), nj_);
  check_size("out.contact_wrenches", out.contact_wrenches.size(), m_);
  check_size("out.acceleration", out.acceleration.size(), nu_);
  check_size("out.delta_f", out.delta_f.size(), m_);
}

void FloatingBaseWbo::reset_force_feedback() {
  integrator_.reset();
  have_prev_ = false;
}

WboStatus FloatingBaseWbo::prepare(const WboInput& in) {
  check_sizes(in);
  const bool integrate = in.dt > 0 && have_prev_;
  if (!in.mass_matrix.allFinite() || !in.bias.allFinite() || !in.external_force.allFinite() ||
      !in.contact_jacobian.allFinite() || !in.contact_points.allFinite() || !in.desired_cop.allFinite() ||
      !in.initial_cops.allFinite() || !in.desired_acceleration.allFinite() || !std::isfinite(in.dt) ||
      (integrate && !in.measured_wrenches.allFinite())) {
    return WboStatus::kNonFiniteInput;
  }

  // Sec. IV-B: scale the diagonal of M (1.3 on the Sarcos robot, sec. V-A).
  m_scaled_ = in.mass_matrix;
  m_scaled_.diagonal() *= options_.mass_diagonal_scale;
  llt_m_.compute(m_scaled_);
  if (llt_m_.info() != Eigen::Success) return WboStatus::kMassMatrixNotPd;

  // Contacts must be independent: J_c J_cᵀ nonsingular (pivoted LDLᵀ's
  // pivots reveal the rank well enough for a 12 × 12 Gram matrix).
  gram_.noalias() = in.contact_jacobian * in.contact_jacobian.transpose();
  ldlt_gram_.compute(gram_);
  if (ldlt_gram_.info() != Eigen::Success) return WboStatus::kSingularJacobian;
  {
    const auto d = ldlt_gram_.vectorD();
    const double d_max = d.maxCoeff();
    if (!(d_max > 0) || !(d.minCoeff() > options_.jacobian_rank_tolerance * d_max)) {
      return WboStatus::kSingularJacobian;
    }
  }

  // Eq. (17): integrate this cycle's measurement against last cycle's optimum.
  if (integrate) {
    err_ = in.measured_wrenches - f_opt_prev_;
    integrator_.update(err_, in.dt);
  }

  // Eq. (19): q̈ = Y x − a, Y = M⁻¹ [S J_cᵀ], a = M⁻¹ (c + g + h + J_cᵀ Δf).
  b_ = in.bias + in.external_force;
  b_.noalias() += in.contact_jacobian.transpose() * integrator_.delta_f();
  a_ = b_;
  llt_m_.solveInPlace(a_);
  y_.leftCols(nj_).setZero();
  y_.block(6, 0, nj_, nj_).setIdentity();  // S = [0; I]
  y_.rightCols(m_) = in.contact_jacobian.transpose();
  llt_m_.solveInPlace(y_);

  // Z_q (eq. 9) = ½ ‖W_q^½ (Y x − a − q̈̂')‖²: H = Ywᵀ Yw, g = −Ywᵀ t.
  yw_ = sqrt_w_q_.asDiagonal() * y_;
  t_ = sqrt_w_q_.cwiseProduct(in.desired_acceleration + a_);
  Eigen::MatrixXd& h = quad_.hessian;
  h.setZero();
  h.selfadjointView<Eigen::Lower>().rankUpdate(yw_.transpose());
  h.triangularView<Eigen::StrictlyUpper>() = h.transpose();
  quad_.gradient.noalias() = -yw_.transpose() * t_;
  quad_.constant = 0.5 * t_.squaredNorm();

  // Z_b (eqs. 5-8) and Z_p (eqs. 15, 16) on the f_c block.
  pf_.setZero();
  for (int i = 0; i < nc_; ++i) {
    const Eigen::Vector3d r_i = in.contact_points.col(i);
    moment_about_point_block(r_i, in.desired_cop, options_.ground_height, p_.block<2, 6>(0, 6 * i));
    moment_about_point_block(r_i, in.initial_cops.col(i), options_.ground_height, pf_.block<2, 6>(2 * i, 6 * i));
  }
  pw_ = options_.w_b.asDiagonal() * p_;
  h.bottomRightCorner(m_, m_).noalias() += p_.transpose() * pw_;
  h.bottomRightCorner(m_, m_).noalias() += options_.w_p * (pf_.transpose() * pf_);

  // Tikhonov ε on the internal part of f_c only (see header): N = I − T⁺ T
  // projects onto the wrenches with zero net force and moment (T of eq. 6,
  // moments about the contacts' centroid for conditioning).
  const Eigen::Vector3d centroid = in.contact_points.rowwise().mean();
  t6_.setZero();
  for (int i = 0; i < nc_; ++i) {
    t6_.block<3, 3>(0, 6 * i).setIdentity();
    t6_.block<3, 3>(3, 6 * i + 3).setIdentity();
    const Eigen::Vector3d d = in.contact_points.col(i) - centroid;
    t6_.block<3, 3>(3, 6 * i) << 0.0, -d.z(), d.y(), d.z(), 0.0, -d.x(), -d.y(), d.x(), 0.0;  // [d×], eq. (7)
  }
  tt_.noalias() = t6_ * t6_.transpose();
  llt6_.compute(tt_);
  if (llt6_.info() != Eigen::Success) return WboStatus::kFactorizationFailed;
  x6_ = t6_;
  llt6_.solveInPlace(x6_);
  internal_.setIdentity();
  internal_.noalias() -= t6_.transpose() * x6_;
  const double mean_diag = h.diagonal().tail(m_).sum() / m_;
  eps_ = options_.regularization * (mean_diag > 0 ? mean_diag : 1.0);
  h.bottomRightCorner(m_, m_) += eps_ * internal_;
  return WboStatus::kOk;
}

WboStatus FloatingBaseWbo::finish(const Eigen::Ref<const Eigen::VectorXd>& x, WboOutput& out) {
  check_size("x", x.size(), nx_);
  check_sizes(out);
  if (!x.allFinite()) return WboStatus::kFactorizationFailed;
  qdd_err_ = t_;
  qdd_err_.noalias() -= yw_ * x;  // W_q^½ (q̈̂' − q̈)
  out.acceleration = -a_;
  out.acceleration.noalias() += y_ * x;
  if (!out.acceleration.allFinite() || !qdd_err_.allFinite()) return WboStatus::kFactorizationFailed;
  out.joint_torque = x.head(nj_);
  out.contact_wrenches = x.tail(m_);
  out.delta_f = integrator_.delta_f();
  out.z_q = 0.5 * qdd_err_.squaredNorm();
  moment2_.noalias() = p_ * x.tail(m_);
  out.z_b = 0.5 * moment2_.dot(options_.w_b.cwiseProduct(moment2_));
  double zp = 0;
  for (int i = 0; i < nc_; ++i) {
    moment2_.noalias() = pf_.block(2 * i, 6 * i, 2, 6) * x.segment(nj_ + 6 * i, 6);
    zp += moment2_.squaredNorm();
  }
  out.z_p = 0.5 * options_.w_p * zp;
  err_.noalias() = internal_ * x.tail(m_);
  out.z_reg = 0.5 * eps_ * err_.squaredNorm();
  out.objective = out.z_b + out.z_q + out.z_p + out.z_reg;
  out.status = WboStatus::kOk;
  f_opt_prev_ = out.contact_wrenches;
  have_prev_ = true;
  return WboStatus::kOk;
}

WboStatus FloatingBaseWbo::fail(WboStatus status, const WboInput& in, WboOutput& out) const {
  check_sizes(out);
  if (in.fallback_torque.size() == nj_ && in.fallback_torque.allFinite()) {
    out.joint_torque = in.fallback_torque;
  } else {
    out.joint_torque.setZero();
  }
  out.contact_wrenches.setZero();
  out.acceleration.setZero();
  out.delta_f = integrator_.delta_f();
  out.z_b = out.z_q = out.z_p = out.z_reg = out.objective = 0;
  out.status = status;
  return status;
}

WboStatus FloatingBaseWbo::solve(const WboInput& in, WboOutput& out) {
  check_sizes(out);
  out.qp_iterations = 0;
  out.active_constraints = 0;
  WboStatus status = prepare(in);
  if (status != WboStatus::kOk) return fail(status, in, out);
  // The normal equations H x = −g (sec. III-B's analytical solution).
  llt_h_.compute(quad_.hessian);
  if (llt_h_.info() != Eigen::Success) return fail(WboStatus::kFactorizationFailed, in, out);
  x_ = -quad_.gradient;
  llt_h_.solveInPlace(x_);
  status = finish(x_, out);
  if (status != WboStatus::kOk) return fail(status, in, out);
  return status;
}

Eigen::VectorXd FloatingBaseWbo::estimate_h(const Eigen::VectorXd& joint_torque0,
                                            const Eigen::MatrixXd& contact_jacobian0,
                                            const Eigen::VectorXd& contact_wrenches0,
                                            const Eigen::VectorXd& gravity0) {
  const Eigen::Index nu = gravity0.size();
  if (nu < 7) check_size("gravity0", nu, 7);
  check_size("joint_torque0", joint_torque0.size(), nu - 6);
  check_shape("contact_jacobian0", contact_jacobian0.rows(), contact_jacobian0.cols(), contact_wrenches0.size(), nu);
  if (!joint_torque0.allFinite() || !contact_jacobian0.allFinite() || !contact_wrenches0.allFinite() ||
      !gravity0.allFinite()) {
    throw std::invalid_argument("estimate_h: expected finite tau0, J_c(q0), f_c0, g(q0), got NaN/Inf");
  }
  // Yamane eq. (14): h = S τ_J⁰ + J_c(q₀)ᵀ f_c⁰ − g(q₀), robot stationary.
  Eigen::VectorXd h = contact_jacobian0.transpose() * contact_wrenches0 - gravity0;
  h.tail(nu - 6) += joint_torque0;
  return h;
}

}  // namespace skinwbc::whole_body
