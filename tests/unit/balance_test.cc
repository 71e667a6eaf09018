// Unit tests of Yamane's balance controller (components/balance): KNV pole
// placement verified by the closed-loop eigenvalues, the LQR's CARE, and the
// COM -> COP controller on the nonlinear pendulum simulated here.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "components/balance/balance_controller.h"
#include "components/balance/inverted_pendulum.h"
#include "components/balance/lqr.h"
#include "components/balance/pole_placement.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/malloc_counter.h"


namespace skinwbc::balance {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXcd;
using cd = std::complex<double>;

// eig(M) matched greedily to the requested poles; max relative error.
double max_relative_pole_error(const MatrixXd& M, const VectorXcd& poles) {
  const VectorXcd e = Eigen::EigenSolver<MatrixXd>(M, false).eigenvalues();
  std::vector<bool> taken(static_cast<std::size_t>(e.size()), false);
  double worst = 0;
  for (Eigen::Index i = 0; i < poles.size(); ++i) {
    Eigen::Index best = -1;
    for (Eigen::Index k = 0; k < e.size(); ++k) {
      if (!taken[k] && (best < 0 || std::abs(e(k) - poles(i)) < std::abs(e(best) - poles(i)))) best = k;
    }
    taken[best] = true;
    worst = std::max(worst, std::abs(e(best) - poles(i)) / std::abs(poles(i)));
  }
  return worst;
}

template <typename F>
void expect_throw_with(F&& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "expected std::invalid_argument containing '" << needle << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

VectorXcd paper_poles() {
  VectorXcd p(8);
  p << -70, -69.5, -69.3, -69.8, -5, -4.8, -4.7, -4.9;
  return p;
}

// Ackermann's formula for one input, K = e_nᵀ C⁻¹ φ(A), C = [b Ab … A^{n−1}b]:
// the comparison the KNV method must beat on ill-conditioned systems.
MatrixXd ackermann(const MatrixXd& A, const Eigen::VectorXd& b, const VectorXcd& poles, double* cond_C) {
  const Eigen::Index n = A.rows();
  MatrixXd C(n, n);
  Eigen::VectorXd v = b;
  for (Eigen::Index i = 0; i < n; ++i) {
    C.col(i) = v;
    v = A * v;
  }
  Eigen::MatrixXcd phi = Eigen::MatrixXcd::Identity(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    phi = phi * (A.cast<cd>() - poles(i) * Eigen::MatrixXcd::Identity(n, n));
  }
  Eigen::VectorXd en = Eigen::VectorXd::Zero(n);
  en(n - 1) = 1;
  const Eigen::VectorXd w = C.transpose().fullPivLu().solve(en);
  const Eigen::VectorXd sv = C.jacobiSvd().singularValues();
  *cond_C = sv(0) / sv(n - 1);
  return w.transpose() * phi.real();
}

// ---------------------------------------------------------------- model ----

TEST(InvertedPendulum, LinearisationMatchesNonlinearDynamicsForSmallAngles) {
  const InvertedPendulumParams params{0.9, 9.81};
  const LinearPendulum lin = linearize(params);
  NonlinearPendulum np(params);
  PendulumState s;
  s << 0.01, -0.02, 1e-4, -2e-4, 0.03, 0.01, 1e-3, 2e-3;
  np.set_state(s);
  const Eigen::Vector2d u(0.2, -0.1);
  const double dt = 1e-3;
  np.step(dt, u, 8);
  const PendulumState s_dot_lin = lin.A * s + lin.B * u;
  const PendulumState s_dot_num = (np.state() - s) / dt;
  // Agreement to O(θ²) and O(dt) effects.
  EXPECT_LT((s_dot_lin - s_dot_num).cwiseAbs().maxCoeff(), 2e-3) << s_dot_lin.transpose() << "\n"
                                                                  << s_dot_num.transpose();
  // Round trip of the angle map.
  Eigen::Vector2d th, thd;
  angles_from_offset(com_offset(0.3, -0.2, 1.1), Eigen::Vector3d::Zero(), th, thd);
  EXPECT_NEAR(th.x(), 0.3, 1e-14);
  EXPECT_NEAR(th.y(), -0.2, 1e-14);
}

// ------------------------------------------------------- pole placement ----

TEST(PolePlacement, PaperPolesOnThePendulum) {
  for (double L : {0.6, 0.85, 1.0, 1.2}) {
    const LinearPendulum lin = linearize({L, 9.81});
    const PolePlacementResult r = place_poles(lin.A, lin.B, paper_poles());
    const double err = max_relative_pole_error(lin.A - lin.B * r.K, paper_poles());
    EXPECT_LT(err, 1e-8) << "L = " << L;
    EXPECT_LT(r.max_relative_error, 1e-8);
    EXPECT_LT(r.eigenvector_condition, 1e6);  // KNV's objective; ~2e5 for these clustered poles
    EXPECT_EQ(r.K.rows(), 2);
    EXPECT_EQ(r.K.cols(), 8);
    std::printf("L = %.2f m: max rel pole error %.2e, eigenvector cond %.3g, %d sweeps, |K| %.4g\n", L, err,
                r.eigenvector_condition, r.sweeps, r.K.norm());
  }
}

TEST(PolePlacement, RandomSystemsWellSeparatedPoles) {
  std::mt19937_64 rng(20261212);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> unif(0.0, 1.0);
  double worst = 0;
  for (int trial = 0; trial < 40; ++trial) {
    // 4..8 states, 2..3 inputs. (A single input leaves no freedom: a random
    // 8-state single-input system can have κ(X) ~ 1e8, which no method
    // beats; SingleInputMatchesTheUniqueGain covers m = 1.)
    const int n = 4 + trial % 5;
    const int m = 2 + trial % 2;
    MatrixXd A(n, n), B(n, m);
    for (int i = 0; i < n * n; ++i) A.data()[i] = normal(rng);
    for (int i = 0; i < n * m; ++i) B.data()[i] = normal(rng);
    // Well separated: n poles on a grid of spacing 1.5 in [−1, −1 − 1.5 n], jittered.
    VectorXcd p(n);
    for (int i = 0; i < n; ++i) p(i) = -1.0 - 1.5 * i - 0.5 * unif(rng);
    std::shuffle(p.data(), p.data() + n, rng);
    const PolePlacementResult r = place_poles(A, B, p);
    const double err = max_relative_pole_error(A - B * r.K, p);
    worst = std::max(worst, err);
    ASSERT_LT(err, 1e-8) << "trial " << trial << " n " << n << " m " << m << " cond " << r.eigenvector_condition;
  }
  std::printf("40 random systems: worst max rel pole error %.2e\n", worst);
}

TEST(PolePlacement, SingleInputMatchesTheUniqueGain) {
  // One input: the gain is unique, so KNV must agree with Ackermann where the
  // latter is well conditioned (a 4-state random system, spread poles).
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int trial = 0; trial < 10; ++trial) {
    MatrixXd A(4, 4), B(4, 1);
    for (int i = 0; i < 16; ++i) A.data()[i] = normal(rng);
    for (int i = 0; i < 4; ++i) B.data()[i] = normal(rng);
    VectorXcd p(4);
    p << -1.0, -2.5, cd(-4.0, 1.0), cd(-4.0, -1.0);
    const PolePlacementResult r = place_poles(A, B, p);
    double cond_C = 0;
    const MatrixXd Ka = ackermann(A, B.col(0), p, &cond_C);
    ASSERT_LT(max_relative_pole_error(A - B * r.K, p), 1e-8) << "trial " << trial;
    if (cond_C < 1e4) {
      EXPECT_LT((r.K - Ka).norm(), 1e-8 * (1.0 + Ka.norm())) << "trial " << trial;
    }
  }
}

TEST(PolePlacement, ComplexConjugatePairs) {
  VectorXcd p(8);
  p << cd(-2, 3), cd(-5, 1), -1.0, cd(-2, -3), -7.0, cd(-5, -1), cd(-3, 0.5), cd(-3, -0.5);
  const LinearPendulum lin = linearize({1.0, 9.81});
  const PolePlacementResult r = place_poles(lin.A, lin.B, p);
  EXPECT_LT(max_relative_pole_error(lin.A - lin.B * r.K, p), 1e-8);
  EXPECT_TRUE(r.K.allFinite());
  EXPECT_LT(r.eigenvector_condition, 1e3);
  // achieved_poles are matched to the request, entry by entry.
  for (int i = 0; i < 8; ++i) EXPECT_LT(std::abs(r.achieved_poles(i) - p(i)), 1e-8 * std::abs(p(i)));
  // Random systems, all poles complex (n = 6, 3 pairs) and m = 1..3.
  std::mt19937_64 rng(99);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int trial = 0; trial < 15; ++trial) {
    const int m = 1 + trial % 3;
    MatrixXd A(6, 6), B(6, m);
    for (int i = 0; i < 36; ++i) A.data()[i] = normal(rng);
    for (int i = 0; i < 6 * m; ++i) B.data()[i] = normal(rng);
    VectorXcd q(6);
    q << cd(-1, 2), cd(-1, -2), cd(-3, 1), cd(-3, -1), cd(-5, 4), cd(-5, -4);
    const PolePlacementResult rr = place_poles(A, B, q);
    ASSERT_LT(max_relative_pole_error(A - B * rr.K, q), 1e-8) << "trial " << trial;
    if (m >= 2) {
      // The sweeps (the pair update included) improve on the starting X.
      PolePlacementOptions no_sweeps;
      no_sweeps.max_sweeps = 0;
      no_sweeps.verify_rtol = 1e300;
      const PolePlacementResult r0 = place_poles(A, B, q, no_sweeps);
      EXPECT_LE(rr.eigenvector_condition, r0.eigenvector_condition) << "trial " << trial;
    }
  }
}

TEST(PolePlacement, RepeatedPolesUpToInputRank) {
  const LinearPendulum lin = linearize({1.0, 9.81});
  VectorXcd p(8);
  p << -3, -3, -4, -4, -5, -5, -6, -6;  // each twice, rank B = 2
  const PolePlacementResult r = place_poles(lin.A, lin.B, p);
  // A double eigenvalue of a non-derogatory perturbation moves by sqrt(eps);
  // KNV gives two independent eigenvectors, so the error stays tiny.
  EXPECT_LT(max_relative_pole_error(lin.A - lin.B * r.K, p), 1e-8);
  EXPECT_LT(r.eigenvector_condition, 1e6);
}

TEST(PolePlacement, IllConditionedSystemWhereAckermannLosesAllDigits) {
  // Stiff: eigenvalues −1 … −3⁷ plus coupling. The controllability matrix of
  // one input has κ ≈ 1e24, so Ackermann's formula is numerically void; KNV
  // with both inputs places the paper's poles from orthogonal bases.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int n = 8;
  MatrixXd A = MatrixXd::Zero(n, n), B(n, 2);
  for (int i = 0; i < n; ++i) A(i, i) = -std::pow(3.0, i);
  for (int i = 0; i < n * n; ++i) A.data()[i] += 0.1 * normal(rng);
  for (int i = 0; i < n * 2; ++i) B.data()[i] = normal(rng);
  const VectorXcd p = paper_poles();

  const PolePlacementResult knv = place_poles(A, B, p);
  const double knv_err = max_relative_pole_error(A - B * knv.K, p);
  double cond_C = 0;
  const MatrixXd Ka = ackermann(A, B.col(0), p, &cond_C);
  const double ack_err = max_relative_pole_error(A - B.col(0) * Ka, p);
  // The same poles with the single input: KNV has no freedom there, and the
  // achievable eigenvector matrix is itself ill-conditioned.
  double single_cond = 0;
  try {
    PolePlacementOptions o;
    o.verify_rtol = 1.0;
    single_cond = place_poles(A, B.col(0), p, o).eigenvector_condition;
  } catch (const std::runtime_error&) {
    single_cond = INFINITY;
  }
  std::printf(
      "stiff system: KNV (2 inputs) max rel error %.2e, eigenvector cond %.3g; Ackermann (1 input) error %.2e, "
      "cond(C) %.3g; single-input eigenvector cond %.3g\n",
      knv_err, knv.eigenvector_condition, ack_err, cond_C, single_cond);
  EXPECT_LT(knv_err, 1e-8);
  EXPECT_GT(ack_err, 1e-4);  // what the test guards against
  EXPECT_GT(cond_C, 1e15);
  EXPECT_LT(knv.eigenvector_condition, 1e7);
}

TEST(PolePlacement, BadInputThrowsWithTheField) {
  const LinearPendulum lin = linearize({1.0, 9.81});
  const MatrixXd A = lin.A, B = lin.B;
  const VectorXcd p = paper_poles();
  expect_throw_with([&] { place_poles(MatrixXd::Zero(3, 4), B, p); }, "A: expected a square");
  expect_throw_with([&] { place_poles(A, MatrixXd::Zero(7, 2), p); }, "B: expected 8 x m");
  expect_throw_with([&] { place_poles(A, B, p.head(7)); }, "expected 8 poles");
  MatrixXd An = A;
  An(1, 1) = NAN;
  expect_throw_with([&] { place_poles(An, B, p); }, "A: expected finite");
  VectorXcd pn = p;
  pn(3) = cd(NAN, 0);
  expect_throw_with([&] { place_poles(A, B, pn); }, "poles: expected finite");
  VectorXcd unpaired = p;
  unpaired(0) = cd(-70, 1);
  expect_throw_with([&] { place_poles(A, B, unpaired); }, "conjugate pairs");
  VectorXcd triple = p;
  triple.head(3).setConstant(-70);
  expect_throw_with([&] { place_poles(A, B, triple); }, "repeated 3 times; expected at most rank(B) = 2");
  MatrixXd Bdep(8, 2);
  Bdep << B.col(0), 2.0 * B.col(0);
  expect_throw_with([&] { place_poles(A, Bdep, p); }, "B: expected full column rank 2, got rank 1");
  // Uncontrollable: a decoupled mode at −3 that the input does not reach.
  MatrixXd Au = MatrixXd::Zero(3, 3);
  Au.diagonal() << -1, -2, -3;
  MatrixXd Bu(3, 1);
  Bu << 1, 1, 0;
  VectorXcd pu(3);
  pu << -4, -5, -6;
  EXPECT_FALSE(is_controllable(Au, Bu));
  EXPECT_TRUE(is_controllable(A, B));
  expect_throw_with([&] { place_poles(Au, Bu, pu); }, "not controllable: the mode at lambda = -3");
}

// ------------------------------------------------------------------ LQR ----

TEST(Lqr, ScalarAnalytic) {
  // 2 a P − P² b²/r + q = 0  →  P = r (a + sqrt(a² + b² q / r)) / b².
  const double a = 1.0, b = 2.0, q = 3.0, r = 0.5;
  const LqrResult res = lqr(MatrixXd::Constant(1, 1, a), MatrixXd::Constant(1, 1, b), MatrixXd::Constant(1, 1, q),
                            MatrixXd::Constant(1, 1, r));
  const double P = r * (a + std::sqrt(a * a + b * b * q / r)) / (b * b);
  EXPECT_NEAR(res.P(0, 0), P, 1e-12 * P);
  EXPECT_NEAR(res.K(0, 0), b * P / r, 1e-12 * b * P / r);
  EXPECT_LT(res.residual, 1e-14);
}

TEST(Lqr, DecoupledDoubleIntegratorsAnalytic) {
  // Two independent double integrators with different weights:
  // K_i = [sqrt(q1/r), sqrt(q2/r + 2 sqrt(q1/r))] per axis, zero coupling.
  MatrixXd A = MatrixXd::Zero(4, 4), B = MatrixXd::Zero(4, 2);
  A(0, 2) = A(1, 3) = 1;
  B(2, 0) = B(3, 1) = 1;
  const Eigen::Vector4d qd(4.0, 9.0, 1.0, 0.25);
  const Eigen::Vector2d rd(0.5, 2.0);
  const LqrResult res = lqr(A, B, qd.asDiagonal().toDenseMatrix(), rd.asDiagonal().toDenseMatrix());
  for (int i = 0; i < 2; ++i) {
    const double k1 = std::sqrt(qd(i) / rd(i));
    const double k2 = std::sqrt(qd(2 + i) / rd(i) + 2 * k1);
    EXPECT_NEAR(res.K(i, i), k1, 1e-10 * k1) << "axis " << i;
    EXPECT_NEAR(res.K(i, 2 + i), k2, 1e-10 * k2) << "axis " << i;
    EXPECT_NEAR(res.K(i, 1 - i), 0.0, 1e-10);
    EXPECT_NEAR(res.K(i, 3 - i), 0.0, 1e-10);
  }
  EXPECT_LT(res.residual, 1e-13);
}

TEST(Lqr, PendulumResidualAndStability) {
  const LinearPendulum lin = linearize({1.0, 9.81});
  for (double rw : {1e-4, 1e-2, 1.0, 100.0}) {
    const LqrResult res = lqr(lin.A, lin.B, default_lqr_q(), rw * Eigen::Matrix2d::Identity());
    const double resid = care_residual(lin.A, lin.B, default_lqr_q(), rw * Eigen::Matrix2d::Identity(), res.P);
    EXPECT_LT(resid, 1e-12) << "R = " << rw << " I";
    EXPECT_LT(res.closed_loop_poles.real().maxCoeff(), 0.0);
    EXPECT_LT((res.P - res.P.transpose()).norm(), 1e-12 * res.P.norm());
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<MatrixXd>(res.P).eigenvalues()(0), 0.0);
    std::printf("LQR R = %g I: residual %.2e, %d sign iterations, %d Newton steps, slowest pole %.3g\n", rw, resid,
                res.sign_iterations, res.refinement_steps, res.closed_loop_poles.real().maxCoeff());
  }
}

TEST(Lqr, BadInputThrows) {
  const LinearPendulum lin = linearize({1.0, 9.81});
  const MatrixXd Q = default_lqr_q(), R = default_lqr_r();
  expect_throw_with([&] { lqr(lin.A, lin.B, Q.topLeftCorner(7, 7), R); }, "Q: expected 8 x 8, got 7 x 7");
  expect_throw_with([&] { lqr(lin.A, lin.B, Q, -R); }, "R: expected positive definite");
  MatrixXd Qa = Q;
  Qa(0, 1) = 1.0;
  expect_throw_with([&] { lqr(lin.A, lin.B, Qa, R); }, "Q: expected a symmetric");
  MatrixXd Qn = Q;
  Qn(0, 0) = -1.0;
  expect_throw_with([&] { lqr(lin.A, lin.B, Qn, R); }, "Q: expected positive semi-definite");
  // Not stabilisable: an unstable mode the input does not reach.
  MatrixXd A = MatrixXd::Zero(2, 2);
  A.diagonal() << 1.0, -1.0;
  MatrixXd B(2, 1);
  B << 0.0, 1.0;
  EXPECT_THROW(lqr(A, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1)), std::runtime_error);
}

// ----------------------------------------------------------- controller ----

struct SimResult {
  double final_com_error = 0;  // |COM_xy − ref_xy| at the end, m
  double max_cop = 0;          // max |COP| seen, m
  double max_tilt = 0;         // max |θ| seen, rad
  bool finite = true;
  bool clamped = false;
};

// Closed loop: the controller's desired COP drives the nonlinear pendulum's
// base (its acceleration u held over the period, so the base lands exactly on
// the desired COP); the measured COP is the base position.
SimResult simulate(BalanceController& ctrl, NonlinearPendulum& plant, double seconds,
                   const std::function<Eigen::Vector3d(double)>& reference,
                   const std::function<void(int, NonlinearPendulum&)>& disturb = {}) {
  SimResult res;
  const double dt = ctrl.config().dt;
  const int steps = static_cast<int>(std::lround(seconds / dt));
  BalanceInput in;
  BalanceOutput out;
  for (int k = 0; k < steps; ++k) {
    if (disturb) disturb(k, plant);
    in.com_reference = reference(k * dt);
    in.com = plant.com();
    in.com_velocity = plant.com_velocity();
    in.cop = plant.base();
    ctrl.update(in, out);
    res.finite = res.finite && out.cop_desired.allFinite() && out.com_predicted.allFinite();
    res.clamped = res.clamped || out.cop_clamped;
    res.max_cop = std::max(res.max_cop, out.cop_desired.norm());
    plant.step(dt, out.base_acceleration, 2);
    res.max_tilt = std::max(res.max_tilt, plant.state().segment<2>(kTheta1).cwiseAbs().maxCoeff());
  }
  res.final_com_error = (plant.com().head<2>() - reference(steps * dt).head<2>()).norm();
  return res;
}

BalanceControllerConfig default_config(GainDesign design) {
  BalanceControllerConfig c;
  c.pendulum = {0.85, 9.81};
  c.dt = 0.001;
  c.design = design;
  return c;
}

class ControllerTest : public ::testing::TestWithParam<GainDesign> {};

TEST_P(ControllerTest, RecoversFromInitialComOffset) {
  BalanceController ctrl(default_config(GetParam()));
  NonlinearPendulum plant(ctrl.config().pendulum);
  PendulumState s = PendulumState::Zero();
  s(kTheta1) = 0.05;  // ≈ 4 cm COM offset
  s(kTheta2) = -0.03;
  plant.set_state(s);
  const SimResult r = simulate(ctrl, plant, 6.0, [](double) { return Eigen::Vector3d(0, 0, 0.85); });
  EXPECT_TRUE(r.finite);
  EXPECT_LT(r.final_com_error, 1e-4);
  EXPECT_LT(r.max_cop, 0.5);
  std::printf("offset: final COM error %.2e m, max |COP| %.3f m\n", r.final_com_error, r.max_cop);
}

TEST_P(ControllerTest, RecoversFromImpulse) {
  BalanceController ctrl(default_config(GetParam()));
  NonlinearPendulum plant(ctrl.config().pendulum);
  plant.set_state(PendulumState::Zero());
  const Eigen::Vector3d ref(0.02, -0.01, 0.85);
  const SimResult r = simulate(
      ctrl, plant, 6.0, [&](double) { return ref; },
      [](int k, NonlinearPendulum& p) {
        if (k == 500) p.push(Eigen::Vector3d(0.3, -0.2, 0.0));  // a push at 0.5 s
      });
  EXPECT_TRUE(r.finite);
  EXPECT_LT(r.final_com_error, 1e-4);
  EXPECT_GT(r.max_tilt, 0.01);  // the push did something
  std::printf("impulse: final COM error %.2e m, max tilt %.3f rad, max |COP| %.3f m\n", r.final_com_error,
              r.max_tilt, r.max_cop);
}

TEST_P(ControllerTest, StepInReferenceComMovesTheCom) {
  BalanceController ctrl(default_config(GetParam()));
  NonlinearPendulum plant(ctrl.config().pendulum);
  plant.set_state(PendulumState::Zero());
  const SimResult r = simulate(ctrl, plant, 6.0, [](double t) {
    return t < 0.5 ? Eigen::Vector3d(0, 0, 0.85) : Eigen::Vector3d(0.05, 0.03, 0.85);
  });
  EXPECT_TRUE(r.finite);
  EXPECT_LT(r.final_com_error, 1e-4);
  std::printf("step: final COM error %.2e m\n", r.final_com_error);
}

INSTANTIATE_TEST_SUITE_P(Designs, ControllerTest,
                         ::testing::Values(GainDesign::kPolePlacement, GainDesign::kLqr),
                         [](const ::testing::TestParamInfo<GainDesign>& i) {
                           return i.param == GainDesign::kPolePlacement ? std::string("PolePlacement")
                                                                        : std::string("Lqr");
                         });

TEST(BalanceController, PredictedComAndCopAreConsistentWithTheModel) {
  BalanceController ctrl(default_config(GainDesign::kPolePlacement));
  BalanceInput in;
  in.com_reference = Eigen::Vector3d(0, 0, 0.85);
  in.com = Eigen::Vector3d(0.01, -0.005, 0.85);
  in.cop = Eigen::Vector2d(0.002, 0.001);
  BalanceOutput out;
  ctrl.update(in, out);
  // Desired COP = base position after one ZOH step of ẍ = u from rest.
  const double dt = ctrl.config().dt;
  EXPECT_NEAR(out.cop_desired.x(), in.cop.x() + 0.5 * dt * dt * out.base_acceleration.x(), 1e-12);
  EXPECT_NEAR(out.cop_desired.y(), in.cop.y() + 0.5 * dt * dt * out.base_acceleration.y(), 1e-12);
  EXPECT_NEAR(ctrl.base_velocity().x(), dt * out.base_acceleration.x(), 1e-12);
  // COM ahead of the COP: the COP moves towards the COM side to push it back.
  EXPECT_GT(out.base_acceleration.x(), 0);
  EXPECT_LT(out.base_acceleration.y(), 0);
  EXPECT_NEAR(out.com_predicted.z(), 0.85, 1e-3);
  EXPECT_LT(ctrl.sampled_spectral_radius(), 1.0);
  EXPECT_GT(ctrl.eigenvector_condition(), 1.0);
}

TEST(BalanceController, ClampsCopToTheSupportBox) {
  BalanceControllerConfig c = default_config(GainDesign::kPolePlacement);
  c.clamp_cop = true;
  c.cop_min = Eigen::Vector2d(-0.02, -0.02);
  c.cop_max = Eigen::Vector2d(0.02, 0.02);
  BalanceController ctrl(c);
  NonlinearPendulum plant(c.pendulum);
  PendulumState s = PendulumState::Zero();
  s(kTheta1) = 0.03;
  plant.set_state(s);
  BalanceInput in;
  BalanceOutput out;
  bool clamped = false;
  double max_cop = 0;
  for (int k = 0; k < 300; ++k) {
    in.com_reference = Eigen::Vector3d(0, 0, 0.85);
    in.com = plant.com();
    in.com_velocity = plant.com_velocity();
    in.cop = plant.base();
    ctrl.update(in, out);
    ASSERT_TRUE(out.cop_desired.allFinite());
    clamped = clamped || out.cop_clamped;
    max_cop = std::max(max_cop, out.cop_desired.cwiseAbs().maxCoeff());
    // The plant's base follows the (clamped) desired COP.
    PendulumState ps = plant.state();
    ps.segment<2>(kX) = out.cop_desired;
    ps.segment<2>(kXDot) = ctrl.base_velocity();
    plant.set_state(ps);
    plant.step(c.dt, Eigen::Vector2d::Zero(), 1);
  }
  EXPECT_TRUE(clamped);
  EXPECT_LE(max_cop, 0.02 + 1e-15);
}

TEST(BalanceController, UpdateDoesNotAllocate) {
  BalanceController ctrl(default_config(GainDesign::kPolePlacement));
  BalanceInput in;
  in.com_reference = Eigen::Vector3d(0.01, 0, 0.85);
  in.com = Eigen::Vector3d(0.0, 0.01, 0.84);
  in.com_velocity = Eigen::Vector3d(0.1, 0, 0);
  BalanceOutput out;
  ctrl.update(in, out);  // first call outside the guard
  const std::size_t mallocs_before = skinwbc::test::thread_mallocs();
  const test::AllocationGuard guard;
  for (int k = 0; k < 1000; ++k) {
    in.cop = out.cop_desired;
    ctrl.update(in, out);
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(skinwbc::test::thread_mallocs() - mallocs_before, 0u);
  // The malloc counter itself works: a dynamic Eigen matrix is counted.
  const std::size_t probe = skinwbc::test::thread_mallocs();
  const Eigen::MatrixXd dyn = Eigen::MatrixXd::Constant(9, 9, 1.0);
  EXPECT_GT(skinwbc::test::thread_mallocs(), probe);
  EXPECT_EQ(dyn(8, 8), 1.0);
}

TEST(BalanceController, BadConfigAndInputThrow) {
  BalanceControllerConfig c = default_config(GainDesign::kPolePlacement);
  c.dt = 0;
  expect_throw_with([&] { BalanceController x(c); }, "BalanceControllerConfig.dt");
  c = default_config(GainDesign::kPolePlacement);
  c.dt = 0.2;  // e^{−70·0.2}: the sampled loop of the continuous design is unstable
  expect_throw_with([&] { BalanceController x(c); }, "sampled closed loop is unstable");
  c = default_config(GainDesign::kPolePlacement);
  c.pendulum.length = -1;
  expect_throw_with([&] { BalanceController x(c); }, "InvertedPendulumParams.length");
  c = default_config(GainDesign::kPolePlacement);
  c.clamp_cop = true;
  c.cop_min = Eigen::Vector2d(0.1, 0);
  c.cop_max = Eigen::Vector2d(0.0, 0.1);
  expect_throw_with([&] { BalanceController x(c); }, "cop_min/cop_max");
  c = default_config(GainDesign::kPolePlacement);
  c.poles(0) = std::complex<double>(-70, 2);
  expect_throw_with([&] { BalanceController x(c); }, "conjugate pairs");

  BalanceController ctrl(default_config(GainDesign::kPolePlacement));
  BalanceInput in;
  in.com = Eigen::Vector3d(0, 0, 0.85);
  BalanceOutput out;
  ctrl.update(in, out);
  const BalanceOutput good = out;
  in.com_velocity.x() = NAN;
  expect_throw_with([&] { ctrl.update(in, out); }, "BalanceInput.com_velocity: expected finite");
  in.com_velocity.x() = 0;
  in.cop.y() = INFINITY;
  expect_throw_with([&] { ctrl.update(in, out); }, "BalanceInput.cop: expected finite");
  in.cop.y() = 0;
  in.com.z() = -0.1;
  expect_throw_with([&] { ctrl.update(in, out); }, "BalanceInput.com: expected the COM above the floor");
  in.com_reference.x() = NAN;
  expect_throw_with([&] { ctrl.update(in, out); }, "BalanceInput.com_reference");
  // A rejected input leaves the output and the controller's state as they were.
  EXPECT_EQ(out.cop_desired, good.cop_desired);
  EXPECT_TRUE(out.cop_desired.allFinite());
  // The same pendulum checks, alone (balance_main, before a controller is
  // built from a sample); the COP is not the pendulum's and is not checked.
  in.com_reference.x() = 0;
  in.cop.x() = NAN;
  expect_throw_with([&] { check_pendulum_input(in); }, "BalanceInput.com: expected the COM above the floor");
  in.com.z() = 0.85;
  EXPECT_NO_THROW(check_pendulum_input(in));
}

}  // namespace
}  // namespace skinwbc::balance
