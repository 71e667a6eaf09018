// Unit tests of Yamane's tracking (eqs. 1, 2) and floating-base whole-body
// optimisation (eqs. 3-9, 14-19) in components/whole_body.

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "components/whole_body/floating_base_wbo.h"
#include "components/whole_body/tracking.h"
#include "tests/support/alloc_counter.h"
#include "tests/unit/whole_body_fixtures.h"

namespace skinwbc::whole_body {
namespace {

using namespace fixtures;  // tests/unit/whole_body_fixtures.h


Eigen::MatrixXd random_matrix(std::mt19937_64& rng, int rows, int cols, double scale = 1.0) {
  std::normal_distribution<double> n01(0.0, 1.0);
  Eigen::MatrixXd m(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) m(i, j) = scale * n01(rng);
  return m;
}

// A non-static cycle: random desired accelerations, Coriolis terms, COP.
void randomise_cycle(std::mt19937_64& rng, WboInput& in) {
  in.desired_acceleration = random_matrix(rng, kNu, 1, 0.5);
  in.bias += random_matrix(rng, kNu, 1, 2.0);
  in.desired_cop += random_matrix(rng, 2, 1, 0.02);
}

// -- eq. (1) --------------------------------------------------------------------

TEST(Tracking, YamaneGainsAreThePapers) {
  const TrackingGains g = TrackingGains::yamane(3);
  ASSERT_EQ(g.kp.size(), 9);
  for (int i = 0; i < 9; ++i) {
    const bool root_position = i >= 3 && i < 6;
    EXPECT_EQ(g.kp(i), root_position ? 3.0 : 7.0) << i;
    EXPECT_EQ(g.kd(i), root_position ? 0.5 : 0.2) << i;
  }
}

TEST(Tracking, Eq1Numbers) {
  const int nj = 2;
  const TrackingGains gains = TrackingGains::yamane(nj);
  FloatingBaseReference ref;
  FloatingBaseState cur;
  ref.state.base_position = Eigen::Vector3d(0.1, -0.2, 1.0);
  cur.base_position = Eigen::Vector3d(0.0, 0.0, 0.9);
  // Reference turned by 0.3 rad about world z relative to the current base.
  cur.base_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX()));
  ref.state.base_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())) * cur.base_orientation;
  ref.state.joint_positions = Eigen::Vector2d(1.0, -1.0);
  cur.joint_positions = Eigen::Vector2d(0.5, -0.5);
  ref.state.velocity = Eigen::VectorXd::LinSpaced(8, 1.0, 8.0);
  cur.velocity = Eigen::VectorXd::Zero(8);
  ref.acceleration = Eigen::VectorXd::Constant(8, 0.1);
  Eigen::VectorXd qdd(8);
  desired_accelerations(gains, ref, cur, qdd);
  Eigen::VectorXd expected(8);
  expected << 0.1 + 0.2 * 1 + 7 * 0.0, 0.1 + 0.2 * 2 + 7 * 0.0, 0.1 + 0.2 * 3 + 7 * 0.3,  // ω: world z
      0.1 + 0.5 * 4 + 3 * 0.1, 0.1 + 0.5 * 5 + 3 * -0.2, 0.1 + 0.5 * 6 + 3 * 0.1,        // v
      0.1 + 0.2 * 7 + 7 * 0.5, 0.1 + 0.2 * 8 + 7 * -0.5;                                  // joints
  EXPECT_LT((qdd - expected).cwiseAbs().maxCoeff(), 1e-12) << qdd.transpose();
}

TEST(Tracking, OrientationErrorIsWorldRotationVector) {
  std::mt19937_64 rng(7);
  for (int k = 0; k < 100; ++k) {
    const Eigen::Quaterniond cur = Eigen::Quaterniond::UnitRandom();
    Eigen::Vector3d e = random_matrix(rng, 3, 1);
    e *= (3.0 * (k + 1) / 101.0) / e.norm();  // angles up to ~3 rad (< π)
    const Eigen::Quaterniond ref = Eigen::Quaterniond(Eigen::AngleAxisd(e.norm(), e.normalized())) * cur;
    EXPECT_LT((orientation_error(ref, cur) - e).norm(), 1e-9) << k;
    // Shortest way round: q and −q are the same rotation.
    Eigen::Quaterniond neg = ref;
    neg.coeffs() = -neg.coeffs();
    EXPECT_LT((orientation_error(neg, cur) - e).norm(), 1e-9) << k;
  }
  EXPECT_EQ(orientation_error(Eigen::Quaterniond::Identity(), Eigen::Quaterniond::Identity()).norm(), 0.0);
}

TEST(Tracking, RejectsBadInputNamingTheField) {
  const TrackingGains gains = TrackingGains::yamane(2);
  FloatingBaseReference ref;
  FloatingBaseState cur;
  ref.state.joint_positions.setZero(2);
  cur.joint_positions.setZero(3);  // wrong
  ref.state.velocity.setZero(8);
  cur.velocity.setZero(8);
  ref.acceleration.setZero(8);
  Eigen::VectorXd qdd(8);
  try {
    desired_accelerations(gains, ref, cur, qdd);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("current.joint_positions: expected size 2, got 3"), std::string::npos)
        << e.what();
  }
  cur.joint_positions.setZero(2);
  cur.base_orientation.coeffs() << 0, 0, 0, 2;
  EXPECT_THROW(desired_accelerations(gains, ref, cur, qdd), std::invalid_argument);
}

// -- eq. (2) --------------------------------------------------------------------

TEST(ContactConsistency, MeetsTheConstraintWithTheMinimumNormChange) {
  std::mt19937_64 rng(11);
  ContactConsistency cc(kNu, kM);
  for (int k = 0; k < 20; ++k) {
    const Humanoid h = make_humanoid(100 + k);
    const Eigen::VectorXd jdot_u = random_matrix(rng, kM, 1, 0.3);
    const Eigen::VectorXd qdd_hat = random_matrix(rng, kNu, 1, 1.0);
    Eigen::VectorXd qdd_prime(kNu);
    const ContactConsistencyReport rep = cc.apply(h.Jc, jdot_u, qdd_hat, qdd_prime);
    ASSERT_EQ(rep.status, ContactConsistencyStatus::kOk);
    EXPECT_EQ(rep.rank, kM);
    EXPECT_LT((h.Jc * qdd_prime + jdot_u).norm(), 1e-10);
    EXPECT_LT(rep.residual, 1e-10);
    // Minimum norm: Δq̈ equals the pseudo-inverse solution of an independent
    // decomposition, and is orthogonal to J_c's null space.
    const Eigen::VectorXd delta = qdd_prime - qdd_hat;
    const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(h.Jc);
    const Eigen::VectorXd ref = cod.solve(Eigen::VectorXd(-h.Jc * qdd_hat - jdot_u));
    EXPECT_LT((delta - ref).norm(), 1e-9 * (1 + ref.norm()));
    const Eigen::MatrixXd kernel = Eigen::FullPivLU<Eigen::MatrixXd>(h.Jc).kernel();
    ASSERT_EQ(kernel.cols(), kNu - kM);
    EXPECT_LT((kernel.transpose() * delta).norm(), 1e-9 * (1 + delta.norm()));
  }
}

TEST(ContactConsistency, ReportsSingularJacobianAndNonFiniteInput) {
  Humanoid h = make_humanoid(5);
  h.Jc.row(8) = h.Jc.row(2);  // foot 2's z velocity = foot 1's: rank 11
  ContactConsistency cc(kNu, kM);
  const Eigen::VectorXd jdot_u = Eigen::VectorXd::Zero(kM);
  const Eigen::VectorXd qdd_hat = Eigen::VectorXd::Ones(kNu);
  Eigen::VectorXd out(kNu);
  ContactConsistencyReport rep = cc.apply(h.Jc, jdot_u, qdd_hat, out);
  EXPECT_EQ(rep.status, ContactConsistencyStatus::kSingular);
  EXPECT_EQ(rep.rank, kM - 1);
  EXPECT_TRUE(out.allFinite());
  EXPECT_LT(rep.sigma_min, 1e-6 * rep.sigma_max);
  // The consistent rows are still met (the duplicated pair agrees here).
  EXPECT_LT((h.Jc * out).norm(), 1e-9);
  Eigen::MatrixXd bad = h.Jc;
  bad(0, 0) = std::nan("");
  rep = cc.apply(bad, jdot_u, qdd_hat, out);
  EXPECT_EQ(rep.status, ContactConsistencyStatus::kNonFinite);
  EXPECT_TRUE(out.allFinite());
  EXPECT_THROW(cc.apply(h.Jc.leftCols(10), jdot_u, qdd_hat, out), std::invalid_argument);
}

// -- the analytic optimum ---------------------------------------------------------

// Z of eq. (18) plus the Tikhonov term, computed from scratch (no Y, no P):
// q̈ from eq. (19) by an independent LU solve, moments from cross products.
// The Tikhonov term ½ ε ‖N f_c‖² with N the projector onto wrenches of zero
// net force and moment (built here from an SVD of T, independently).
double internal_penalty(const Humanoid& h, double eps, const Eigen::VectorXd& f) {
  Eigen::MatrixXd T(6, kM);
  for (int i = 0; i < kNc; ++i) {
    T.block<3, 3>(0, 6 * i).setIdentity();
    T.block<3, 3>(0, 6 * i + 3).setZero();
    T.block<3, 3>(3, 6 * i) = skew(h.r.col(i));
    T.block<3, 3>(3, 6 * i + 3).setIdentity();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(T, Eigen::ComputeFullV);
  const Eigen::MatrixXd null = svd.matrixV().rightCols(kM - 6);
  return 0.5 * eps * (null.transpose() * f).squaredNorm();
}

double objective_from_scratch(const Humanoid& h, const WboInput& in, const WboOptions& o, double eps,
                              const Eigen::VectorXd& x, const Eigen::VectorXd& delta_f) {
  Eigen::MatrixXd M = in.mass_matrix;
  M.diagonal() *= o.mass_diagonal_scale;
  Eigen::VectorXd gen = -in.bias - in.external_force - in.contact_jacobian.transpose() * delta_f;
  gen.tail(kNj) += x.head(kNj);
  gen += in.contact_jacobian.transpose() * x.tail(kM);
  const Eigen::VectorXd qdd = M.partialPivLu().solve(gen);
  const Eigen::VectorXd e = in.desired_acceleration - qdd;
  const double zq = 0.5 * e.squaredNorm() * o.w_q;
  Eigen::Vector3d mb = Eigen::Vector3d::Zero();
  double zp = 0;
  for (int i = 0; i < kNc; ++i) {
    const Eigen::VectorXd f6 = x.segment(kNj + 6 * i, 6);
    mb += moment_about(h.r.col(i), f6, in.desired_cop);
    zp += moment_about(h.r.col(i), f6, in.initial_cops.col(i)).head<2>().squaredNorm();
  }
  const double zb = 0.5 * (o.w_b(0) * mb.x() * mb.x() + o.w_b(1) * mb.y() * mb.y());
  return zb + zq + 0.5 * o.w_p * zp + internal_penalty(h, eps, x.tail(kM));
}

TEST(FloatingBaseWbo, AnalyticOptimumHasZeroGradient) {
  std::mt19937_64 rng(3);
  WboOptions o;
  o.mass_diagonal_scale = 1.3;
  o.regularization = 1e-6;  // well-posed enough for central differences
  FloatingBaseWbo wbo(kNj, kNc, o);
  const Humanoid h = make_humanoid(21);
  WboInput in = wbo.make_input();
  WboOutput out = wbo.make_output();
  fill_input(h, in);
  randomise_cycle(rng, in);
  in.external_force = random_matrix(rng, kNu, 1, 3.0);
  ASSERT_EQ(wbo.solve(in, out), WboStatus::kOk);
  Eigen::VectorXd x(kNj + kM);
  x << out.joint_torque, out.contact_wrenches;
  const double eps = wbo.regularization_used();
  const double z0 = objective_from_scratch(h, in, o, eps, x, out.delta_f);
  EXPECT_NEAR(z0, out.objective, 1e-9 * (1 + std::abs(z0)))
      << "z_b " << out.z_b << " z_q " << out.z_q << " z_p " << out.z_p << " z_reg " << out.z_reg;
  // Central differences in every coordinate: ∂Z/∂x_k ≈ 0 at the optimum,
  // compared with the gradient at a perturbed point (scale).
  const double step = 1e-3;
  double max_grad = 0, max_grad_off = 0;
  const Eigen::VectorXd x_off = x + random_matrix(rng, kNj + kM, 1, 1.0);
  for (int k = 0; k < x.size(); ++k) {
    Eigen::VectorXd xp = x, xm = x;
    xp(k) += step;
    xm(k) -= step;
    const double gk = (objective_from_scratch(h, in, o, eps, xp, out.delta_f) -
                       objective_from_scratch(h, in, o, eps, xm, out.delta_f)) / (2 * step);
    max_grad = std::max(max_grad, std::abs(gk));
    xp = x_off;
    xm = x_off;
    xp(k) += step;
    xm(k) -= step;
    const double gk_off = (objective_from_scratch(h, in, o, eps, xp, out.delta_f) -
                           objective_from_scratch(h, in, o, eps, xm, out.delta_f)) / (2 * step);
    max_grad_off = std::max(max_grad_off, std::abs(gk_off));
  }
  std::printf("max |dZ/dx| at the optimum %.3e, at a perturbed point %.3e\n", max_grad, max_grad_off);
  EXPECT_LT(max_grad, 1e-6 * max_grad_off);
  // The quadratic's own normal equations H x + g = 0.
  const WboQuadratic& q = wbo.quadratic();
  EXPECT_LT((q.hessian * x + q.gradient).norm(), 1e-9 * q.gradient.norm());
  // Z terms add up and match the quadratic.
  EXPECT_NEAR(out.z_b + out.z_q + out.z_p + out.z_reg, out.objective, 1e-12 * (1 + out.objective));
  EXPECT_NEAR(0.5 * x.dot(q.hessian * x) + q.gradient.dot(x) + q.constant, out.objective,
              1e-7 * (1 + q.constant));
}

TEST(FloatingBaseWbo, EquationOfMotionHoldsForThePredictedAcceleration) {
  std::mt19937_64 rng(4);
  WboOptions o;
  o.mass_diagonal_scale = 1.3;
  FloatingBaseWbo wbo(kNj, kNc, o);
  const Humanoid h = make_humanoid(22);
  WboInput in = wbo.make_input();
  WboOutput out = wbo.make_output();
  fill_input(h, in);
  for (int k = 0; k < 5; ++k) {  // a few cycles so that Δf of eq. (17) is non-zero
    randomise_cycle(rng, in);
    in.measured_wrenches = random_matrix(rng, kM, 1, 50.0);
    in.dt = 0.002;
    in.external_force = random_matrix(rng, kNu, 1, 1.0);
    ASSERT_EQ(wbo.solve(in, out), WboStatus::kOk);
  }
  ASSERT_GT(out.delta_f.norm(), 0.0);
  Eigen::MatrixXd M = h.M;
  M.diagonal() *= 1.3;
  // Eq. (19): M q̈ + c + g + h + J_cᵀ Δf = S τ + J_cᵀ f_c.
  Eigen::VectorXd lhs = M * out.acceleration + in.bias + in.external_force + h.Jc.transpose() * out.delta_f;
  Eigen::VectorXd rhs = h.Jc.transpose() * out.contact_wrenches;
  rhs.tail(kNj) += out.joint_torque;
  EXPECT_LT((lhs - rhs).norm(), 1e-9 * rhs.norm()) << (lhs - rhs).transpose();
}

TEST(FloatingBaseWbo, StaticPoseReproducesTheStaticContactForces) {
  for (const double alpha : {0.5, 0.3, 0.8}) {
    const Humanoid h = make_humanoid(30, alpha);
    FloatingBaseWbo wbo(kNj, kNc);  // the paper's weights, no model error
    WboInput in = wbo.make_input();
    WboOutput out = wbo.make_output();
    fill_input(h, in);  // q̈̂' = 0, bias = g, r_b under the COM
    ASSERT_EQ(wbo.solve(in, out), WboStatus::kOk);
    const double mg = kMass * kG0;
    // Exact up to the Tikhonov term's pull on the internal wrench (1e-10).
    EXPECT_LT(out.acceleration.norm(), 1e-5);
    EXPECT_NEAR(out.contact_wrenches(2) + out.contact_wrenches(8), mg, 1e-5 * mg);
    EXPECT_LT((out.contact_wrenches.segment<2>(0) + out.contact_wrenches.segment<2>(6)).norm(), 1e-5 * mg);
    // The split between the feet puts the COP of each foot at its initial
    // COP and the total COP under the COM: f_z,1 = α m g.
    EXPECT_NEAR(out.contact_wrenches(2), alpha * mg, 1e-4 * mg) << alpha;
    EXPECT_NEAR(out.contact_wrenches(8), (1 - alpha) * mg, 1e-4 * mg) << alpha;
    for (int i = 0; i < kNc; ++i) {
      const Eigen::VectorXd f6 = out.contact_wrenches.segment(6 * i, 6);
      // A squeeze between the feet is free in Yamane's cost; the Tikhonov
      // term keeps it small.
      EXPECT_LT(f6.head<2>().norm(), 1e-3 * mg);
      EXPECT_LT(moment_about(h.r.col(i), f6, h.cop0.col(i)).head<2>().norm() / f6(2), 1e-5) << "COP off by (m)";
    }
    EXPECT_LT(out.z_b + out.z_q + out.z_p, 1e-6)
        << "z_b " << out.z_b << " z_q " << out.z_q << " z_p " << out.z_p << " z_reg " << out.z_reg << "\n"
        << out.contact_wrenches.transpose();
  }
}

TEST(FloatingBaseWbo, DesiredCopIsReachedWhenWbDominates) {
  std::mt19937_64 rng(5);
  WboOptions o;
  o.w_b = Eigen::Vector2d(1e4, 1e4);
  o.w_p = 0.0;
  FloatingBaseWbo wbo(kNj, kNc, o);
  FloatingBaseWbo plain(kNj, kNc, [] { WboOptions p; p.w_b.setZero(); p.w_p = 0; return p; }());
  for (int k = 0; k < 5; ++k) {
    const Humanoid h = make_humanoid(40 + k);
    WboInput in = wbo.make_input();
    WboOutput out = wbo.make_output(), out_plain = plain.make_output();
    fill_input(h, in);
    randomise_cycle(rng, in);
    in.desired_cop += Eigen::Vector2d(0.03, -0.02);  // off the COM: needs a COM acceleration
    ASSERT_EQ(wbo.solve(in, out), WboStatus::kOk);
    ASSERT_EQ(plain.solve(in, out_plain), WboStatus::kOk);
    Eigen::Vector3d m = Eigen::Vector3d::Zero(), m_plain = Eigen::Vector3d::Zero();
    double fz = 0;
    for (int i = 0; i < kNc; ++i) {
      m += moment_about(h.r.col(i), out.contact_wrenches.segment(6 * i, 6), in.desired_cop);
      m_plain += moment_about(h.r.col(i), out_plain.contact_wrenches.segment(6 * i, 6), in.desired_cop);
      fz += out.contact_wrenches(6 * i + 2);
    }
    // COP = r_b to 0.1 mm, where the unweighted optimum misses it by far more.
    EXPECT_LT(m.head<2>().norm() / fz, 1e-4) << k;
    EXPECT_GT(m_plain.head<2>().norm() / fz, 1e-3) << k;
  }
}

TEST(FloatingBaseWbo, ZpDrivesEachFootCopToItsInitialCop) {
  std::mt19937_64 rng(6);
  WboOptions o;
  o.w_b.setZero();
  o.w_p = 1e4;
  WboOptions o0 = o;
  o0.w_p = 0.0;
  FloatingBaseWbo wbo(kNj, kNc, o), wbo0(kNj, kNc, o0);
  for (int k = 0; k < 5; ++k) {
    const Humanoid h = make_humanoid(50 + k);
    WboInput in = wbo.make_input();
    WboOutput out = wbo.make_output(), out0 = wbo0.make_output();
    fill_input(h, in);
    randomise_cycle(rng, in);
    ASSERT_EQ(wbo.solve(in, out), WboStatus::kOk);
    ASSERT_EQ(wbo0.solve(in, out0), WboStatus::kOk);
    double worst = 0, worst0 = 0;
    for (int i = 0; i < kNc; ++i) {
      const Eigen::VectorXd f6 = out.contact_wrenches.segment(6 * i, 6);
      const Eigen::VectorXd f60 = out0.contact_wrenches.segment(6 * i, 6);
      worst = std::max(worst, moment_about(h.r.col(i), f6, h.cop0.col(i)).head<2>().norm() / std::abs(f6(2)));
      worst0 = std::max(worst0, moment_about(h.r.col(i), f60, h.cop0.col(i)).head<2>().norm() / std::abs(f60(2)));
    }
    EXPECT_LT(worst, 1e-4) << k << ": foot COP off its initial COP by " << worst << " m";
    EXPECT_GT(worst0, 1e-3) << k;
  }
}

TEST(FloatingBaseWbo, EstimateHRecoversAConstantExternalForce) {
  std::mt19937_64 rng(8);
  const Humanoid h = make_humanoid(60);
  // A hose pulls the base with 30 N sideways and 20 N up at a point 0.3 m
  // behind the base origin: generalised force J_extᵀ F, i.e. h = −J_extᵀ F.
  const Eigen::Vector3d F(0.0, 30.0, 20.0), lever(-0.3, 0.0, 0.1);
  Eigen::MatrixXd J_ext = Eigen::MatrixXd::Zero(3, kNu);
  J_ext.block<3, 3>(0, 0) = -skew(lever);
  J_ext.block<3, 3>(0, 3).setIdentity();
  J_ext.rightCols(kNj) = random_matrix(rng, 3, kNj, 0.2);
  const Eigen::VectorXd h_true = -J_ext.transpose() * F;
  // A stationary state consistent with it: base rows by contact forces
  // (minimum-norm), joint rows by torques.
  const Eigen::VectorXd rhs = h.g + h_true;  // = S τ0 + J_cᵀ f0
  const Eigen::MatrixXd Jb_t = h.Jc.leftCols(6).transpose();
  const Eigen::VectorXd f0 = Jb_t.completeOrthogonalDecomposition().solve(Eigen::VectorXd(rhs.head(6)));
  const Eigen::VectorXd tau0 = (rhs - h.Jc.transpose() * f0).tail(kNj);
  const Eigen::VectorXd h_est = FloatingBaseWbo::estimate_h(tau0, h.Jc, f0, h.g);
  EXPECT_LT((h_est - h_true).norm(), 1e-9 * h_true.norm());
  // With h, the optimum holds the pose (q̈ = 0) under the pull when the
  // desired COP is the one the pull requires (and Z_p is off, as the pull
  // moves the feet's COPs).
  WboOptions o;
  o.w_p = 0.0;
  FloatingBaseWbo wbo(kNj, kNc, o);
  WboInput in = wbo.make_input();
  WboOutput out = wbo.make_output();
  fill_input(h, in);
  in.external_force = h_est;
  Eigen::Vector3d F_tot = Eigen::Vector3d::Zero(), N_tot = Eigen::Vector3d::Zero();  // about the origin
  for (int i = 0; i < kNc; ++i) {
    F_tot += f0.segment<3>(6 * i);
    N_tot += f0.segment<3>(6 * i + 3) + h.r.col(i).cross(f0.segment<3>(6 * i));
  }
  in.desired_cop = Eigen::Vector2d(-N_tot.y() / F_tot.z(), N_tot.x() / F_tot.z());
  ASSERT_EQ(wbo.solve(in, out), WboStatus::kOk);
  EXPECT_LT(out.acceleration.norm(), 1e-5);
  EXPECT_NEAR(out.contact_wrenches(2) + out.contact_wrenches(8), kMass * kG0 - F.z(), 1e-3);
  EXPECT_NEAR(out.contact_wrenches(1) + out.contact_wrenches(7), -F.y(), 1e-3);
  // Without h the same cycle predicts a fall.
  in.external_force.setZero();
  ASSERT_EQ(wbo.solve(in, out), WboStatus::kOk);
  EXPECT_GT(out.acceleration.norm(), 0.1);
  EXPECT_THROW(FloatingBaseWbo::estimate_h(tau0.head(3), h.Jc, f0, h.g), std::invalid_argument);
}

// -- eq. (17) -----------------------------------------------------------------------

TEST(ContactForceIntegrator, IntegratesOnlyVerticalForceAndHorizontalMoments) {
  ContactForceIntegrator integ(2, 10.0);
  const Eigen::VectorXd err = Eigen::VectorXd::LinSpaced(12, 1.0, 12.0);
  ASSERT_TRUE(integ.update(err, 0.01));
  ASSERT_TRUE(integ.update(err, 0.01));
  for (int i = 0; i < 12; ++i) {
    const bool fed = (i % 6) >= 2 && (i % 6) <= 4;
    EXPECT_DOUBLE_EQ(integ.delta_f()(i), fed ? 10.0 * 0.02 * err(i) : 0.0) << i;
  }
  Eigen::VectorXd nan_err = err;
  nan_err(3) = std::nan("");
  EXPECT_FALSE(integ.update(nan_err, 0.01));
  EXPECT_TRUE(integ.delta_f().allFinite());
  EXPECT_THROW(integ.update(err, -1.0), std::invalid_argument);
  integ.reset();
  EXPECT_EQ(integ.integral().norm(), 0.0);
}

TEST(FloatingBaseWbo, ForceFeedbackDrivesTheOptimumToTheMeasuredForces) {
  // Toy closed loop: the real robot carries 4 kg the model lacks, above the
  // left foot. It stands still, so the contact wrenches it actually feels
  // are those that balance the commanded torques and its true gravity:
  // f_act = (J_cᵀ)⁺ (g_true − S τ). Each cycle measures f_act from the
  // previous command and eq. (17) feeds the difference back.
  const Humanoid h = make_humanoid(70, 0.5);
  const Eigen::Vector3d p_e = h.r.col(0) + Eigen::Vector3d(0.0, 0.0, 0.3), F_e(0.0, 0.0, -4.0 * kG0);
  Eigen::MatrixXd J_e = Eigen::MatrixXd::Zero(3, kNu);
  J_e.block<3, 3>(0, 0) = -skew(p_e - h.base);
  J_e.block<3, 3>(0, 3).setIdentity();
  const Eigen::VectorXd g_true = h.g - J_e.transpose() * F_e;
  const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> plant(h.Jc.transpose());
  auto actual_wrenches = [&](const Eigen::VectorXd& tau) {
    Eigen::VectorXd gen = g_true;
    gen.tail(kNj) -= tau;
    return Eigen::VectorXd(plant.solve(gen));
  };
  auto selected_error = [&](const Eigen::VectorXd& f_opt, const Eigen::VectorXd& f_act) {
    double e = 0;
    for (int i = 0; i < kM; ++i) {
      if (ContactForceIntegrator::is_fed_back(i % 6)) e = std::max(e, std::abs(f_opt(i) - f_act(i)));
    }
    return e;
  };
  FloatingBaseWbo wbo(kNj, kNc);
  WboInput in = wbo.make_input();
  WboOutput out = wbo.make_output();
  fill_input(h, in);
  in.dt = 0.002;
  ASSERT_EQ(wbo.solve(in, out), WboStatus::kOk);  // no measurement yet: Δf = 0
  const double err0 = selected_error(out.contact_wrenches, actual_wrenches(out.joint_torque));
  double err = 0;
  for (int k = 0; k < 2500; ++k) {  // 5 s at 500 Hz
    in.measured_wrenches = actual_wrenches(out.joint_torque);
    ASSERT_EQ(wbo.solve(in, out), WboStatus::kOk);
    err = selected_error(out.contact_wrenches, actual_wrenches(out.joint_torque));
  }
  std::printf("eq. (17) loop: max |f_opt - f_act| over f_z, N_x, N_y: %.3g at start, %.3g after 5 s\n", err0, err);
  EXPECT_GT(err0, 5.0);
  EXPECT_LT(err, 1e-3 * err0);
  EXPECT_GT(out.delta_f.norm(), 1.0);
  wbo.reset_force_feedback();
  EXPECT_EQ(wbo.force_integrator().delta_f().norm(), 0.0);
}

// -- sec. V-A hand-over ---------------------------------------------------------

TEST(PostureBlend, EndpointsAndSmoothness) {
  const PostureBlend blend(2.0);
  EXPECT_EQ(blend.weight(-1.0), 0.0);
  EXPECT_EQ(blend.weight(0.0), 0.0);
  EXPECT_EQ(blend.weight(2.0), 1.0);
  EXPECT_EQ(blend.weight(5.0), 1.0);
  EXPECT_NEAR(blend.weight(1.0), 0.5, 1e-15);
  const double h = 1e-4;
  for (const double t : {0.0, 2.0}) {  // zero slope and curvature at both ends
    const double slope = (blend.weight(t + h) - blend.weight(t - h)) / (2 * h);
    const double curv = (blend.weight(t + h) - 2 * blend.weight(t) + blend.weight(t - h)) / (h * h);
    EXPECT_NEAR(slope, 0.0, 1e-6) << t;
    EXPECT_NEAR(curv, 0.0, 1e-3) << t;
  }
  double prev = 0;
  for (int k = 1; k <= 2000; ++k) {
    const double s = blend.weight(k * 0.001);
    EXPECT_GE(s, prev);
    EXPECT_LE(s - prev, 0.001 * 1.875 + 1e-12);  // max slope 15/8 per T
    prev = s;
  }
  const Eigen::Vector3d pd(1, 2, 3), opt(-1, 0, 5);
  Eigen::Vector3d out;
  blend.blend(0.0, pd, opt, out);
  EXPECT_EQ(out, pd);
  blend.blend(2.0, pd, opt, out);
  EXPECT_EQ(out, opt);
  blend.blend(1.0, pd, opt, out);
  EXPECT_LT((out - 0.5 * (pd + opt)).norm(), 1e-14);
  Eigen::Vector3d bad = opt;
  bad(1) = std::nan("");
  blend.blend(1.5, pd, bad, out);
  EXPECT_EQ(out, pd);
  EXPECT_THROW(PostureBlend(0.0), std::invalid_argument);
}

// -- the posture PD's inertia -----------------------------------------------------

// A base spinning about z (inertia I_b about its axis) and one link on a
// joint along that axis (I_l): u = [ω; v; q̇], M = [[I_b + I_l, I_l], [I_l,
// I_l]] in (ω_z, q̇). With the base free the joint's motor meets the two
// bodies' reduced inertia I_b I_l / (I_b + I_l), not M_jj = I_l.
TEST(JointEffectiveInertia, IsTheReducedInertiaOfABaseAndOneLink) {
  const double ib = 3.0, il = 0.5;
  Eigen::MatrixXd m = Eigen::MatrixXd::Identity(7, 7) * 10.0;  // mass 10, the other rotations
  m(2, 2) = ib + il;
  m(2, 6) = m(6, 2) = il;
  m(6, 6) = il;
  JointEffectiveInertia inertia(7);
  Eigen::VectorXd out(1);
  ASSERT_TRUE(inertia.compute(m, out));
  EXPECT_NEAR(out[0], ib * il / (ib + il), 1e-14);
  // A heavy base: the link alone; a base as light as the link: half of it.
  m(2, 2) = 1e9 + il;
  ASSERT_TRUE(inertia.compute(m, out));
  EXPECT_NEAR(out[0], il, 1e-9);
  m(2, 2) = 2 * il;
  ASSERT_TRUE(inertia.compute(m, out));
  EXPECT_NEAR(out[0], il / 2, 1e-14);
}

// On a random mass matrix: 1 / (M⁻¹)_jj, never above M_jj, and never above
// the inertia the joint meets with contacts (any J_c): the least of them.
TEST(JointEffectiveInertia, IsTheLeastInertiaOverContactStatesAndAllocatesNothing) {
  std::mt19937_64 rng(7);
  constexpr int kN = 14;
  const Eigen::MatrixXd a = random_matrix(rng, kN, kN);
  const Eigen::MatrixXd m = a * a.transpose() + 0.1 * Eigen::MatrixXd::Identity(kN, kN);
  const Eigen::MatrixXd minv = m.inverse();
  const Eigen::MatrixXd jc = random_matrix(rng, 6, kN);
  const Eigen::MatrixXd p = minv - minv * jc.transpose() * (jc * minv * jc.transpose()).inverse() * jc * minv;
  JointEffectiveInertia inertia(kN);
  Eigen::VectorXd out(kN - 6);
  std::size_t allocations = 0;
  bool ok = false;
  {
    test::AllocationGuard guard;
    ok = inertia.compute(m, out);
    allocations = guard.count();
  }
  ASSERT_TRUE(ok);
  EXPECT_EQ(allocations, 0u);
  for (int j = 0; j < kN - 6; ++j) {
    const int u = 6 + j;
    EXPECT_NEAR(out[j], 1.0 / minv(u, u), 1e-9 * out[j]) << j;
    EXPECT_LE(out[j], m(u, u) * (1 + 1e-12)) << j;
    EXPECT_LE(out[j], 1.0 / p(u, u) * (1 + 1e-9)) << j;
  }
}

TEST(JointEffectiveInertia, RefusesAMatrixThatIsNoInertia) {
  JointEffectiveInertia inertia(8);
  Eigen::VectorXd out = Eigen::VectorXd::Constant(2, 42.0);
  Eigen::MatrixXd m = Eigen::MatrixXd::Identity(8, 8);
  m(7, 7) = -1.0;  // not positive definite
  EXPECT_FALSE(inertia.compute(m, out));
  m(7, 7) = std::nan("");
  EXPECT_FALSE(inertia.compute(m, out));
  EXPECT_EQ(out, Eigen::VectorXd::Constant(2, 42.0)) << "untouched on refusal";
  EXPECT_THROW(inertia.compute(Eigen::MatrixXd::Identity(7, 7), out), std::invalid_argument);
  Eigen::VectorXd wrong(3);
  EXPECT_THROW(inertia.compute(Eigen::MatrixXd::Identity(8, 8), wrong), std::invalid_argument);
  EXPECT_THROW(JointEffectiveInertia(6), std::invalid_argument);
}

// -- bad input --------------------------------------------------------------------

void expect_fallback(const WboOutput& out, const WboInput& in, WboStatus expected) {
  EXPECT_EQ(out.status, expected) << to_string(out.status);
  EXPECT_TRUE(out.joint_torque.allFinite());
  EXPECT_TRUE(out.contact_wrenches.allFinite());
  EXPECT_TRUE(out.acceleration.allFinite());
  EXPECT_TRUE(std::isfinite(out.objective));
  if (in.fallback_torque.allFinite()) {
    EXPECT_EQ(out.joint_torque, in.fallback_torque);
  } else {
    EXPECT_EQ(out.joint_torque.norm(), 0.0);
  }
}

TEST(FloatingBaseWbo, SingularJacobianAndBadValuesGiveTheFallback) {
  const Humanoid h = make_humanoid(80);
  FloatingBaseWbo wbo(kNj, kNc);
  WboInput in = wbo.make_input();
  WboOutput out = wbo.make_output();
  fill_input(h, in);
  in.fallback_torque = Eigen::VectorXd::LinSpaced(kNj, -5.0, 5.0);  // the caller's PD posture torque
  ASSERT_EQ(wbo.solve(in, out), WboStatus::kOk);

  WboInput singular = in;
  singular.contact_jacobian.row(9) = singular.contact_jacobian.row(3);  // two identical rows
  wbo.solve(singular, out);
  expect_fallback(out, singular, WboStatus::kSingularJacobian);

  WboInput nan_m = in;
  nan_m.mass_matrix(4, 7) = std::nan("");
  wbo.solve(nan_m, out);
  expect_fallback(out, nan_m, WboStatus::kNonFiniteInput);

  for (Eigen::VectorXd WboInput::*field : {&WboInput::bias, &WboInput::desired_acceleration, &WboInput::external_force}) {
    WboInput bad = in;
    (bad.*field)(3) = std::numeric_limits<double>::infinity();
    wbo.solve(bad, out);
    expect_fallback(out, bad, WboStatus::kNonFiniteInput);
  }

  WboInput not_pd = in;
  not_pd.mass_matrix(10, 10) = -1.0;
  wbo.solve(not_pd, out);
  expect_fallback(out, not_pd, WboStatus::kMassMatrixNotPd);

  WboInput nan_fallback = nan_m;
  nan_fallback.fallback_torque(0) = std::nan("");
  wbo.solve(nan_fallback, out);
  expect_fallback(out, nan_fallback, WboStatus::kNonFiniteInput);

  // Recovers on the next good cycle.
  EXPECT_EQ(wbo.solve(in, out), WboStatus::kOk);
}

TEST(FloatingBaseWbo, RejectsWrongSizesNamingTheField) {
  FloatingBaseWbo wbo(kNj, kNc);
  WboInput in = wbo.make_input();
  WboOutput out = wbo.make_output();
  in.contact_jacobian.resize(6, kNu);
  try {
    wbo.solve(in, out);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("contact_jacobian: expected 12 x 34, got 6 x 34"), std::string::npos)
        << e.what();
  }
  WboOptions o;
  o.w_q_per_dof = Eigen::VectorXd::Ones(5);
  EXPECT_THROW(FloatingBaseWbo(kNj, kNc, o), std::invalid_argument);
  o = WboOptions{};
  o.mass_diagonal_scale = 0;
  EXPECT_THROW(FloatingBaseWbo(kNj, kNc, o), std::invalid_argument);
}

TEST(FloatingBaseWbo, PerDofWqWeightsTheAccelerationErrors) {
  std::mt19937_64 rng(9);
  const Humanoid h = make_humanoid(90);
  WboOptions o;
  o.w_q_per_dof = Eigen::VectorXd::Ones(kNu);
  o.w_q_per_dof(20) = 1e4;  // joint 14 must track
  FloatingBaseWbo wbo(kNj, kNc, o), ref(kNj, kNc);
  WboInput in = wbo.make_input();
  WboOutput out = wbo.make_output(), out_ref = ref.make_output();
  fill_input(h, in);
  randomise_cycle(rng, in);
  ASSERT_EQ(wbo.solve(in, out), WboStatus::kOk);
  ASSERT_EQ(ref.solve(in, out_ref), WboStatus::kOk);
  const double e = std::abs(out.acceleration(20) - in.desired_acceleration(20));
  const double e_ref = std::abs(out_ref.acceleration(20) - in.desired_acceleration(20));
  EXPECT_LT(e, 0.01 * e_ref + 1e-9);
}

// -- real time ---------------------------------------------------------------------

TEST(FloatingBaseWbo, SolveAllocatesNothing) {
  std::mt19937_64 rng(10);
  const Humanoid h = make_humanoid(95);
  FloatingBaseWbo wbo(kNj, kNc);
  ContactConsistency cc(kNu, kM);
  WboInput in = wbo.make_input();
  WboOutput out = wbo.make_output();
  fill_input(h, in);
  randomise_cycle(rng, in);
  in.dt = 0.002;
  const Eigen::VectorXd jdot_u = random_matrix(rng, kM, 1, 0.1);
  Eigen::VectorXd qdd_hat = in.desired_acceleration;
  ASSERT_EQ(wbo.solve(in, out), WboStatus::kOk);  // first call
  constexpr int kCalls = 2000;
  double sink = 0;
  std::size_t allocations = 0;
  const auto t0 = std::chrono::steady_clock::now();
  {
    test::AllocationGuard guard;
    for (int k = 0; k < kCalls; ++k) {
      in.desired_cop(0) += 1e-6;
      cc.apply(in.contact_jacobian, jdot_u, qdd_hat, in.desired_acceleration);
      wbo.solve(in, out);
      sink += out.joint_torque(0);
    }
    allocations = guard.count();
  }
  const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / kCalls;
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(std::isfinite(sink));
  // Timing of solve() alone.
  const auto t1 = std::chrono::steady_clock::now();
  for (int k = 0; k < kCalls; ++k) {
    wbo.solve(in, out);
    sink += out.joint_torque(0);
  }
  const double us_solve =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t1).count() / kCalls;
  std::printf("FloatingBaseWbo::solve (nu = 34, 2 feet): %.1f us per call; with eq. (2): %.1f us\n", us_solve, us);
  RecordProperty("solve_us", std::to_string(us_solve));
}

}  // namespace
}  // namespace skinwbc::whole_body
