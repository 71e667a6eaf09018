// Unit tests of the inequality-constrained whole-body QP
// (components/whole_body/contact_qp.h): the Goldfarb–Idnani solver against
// python3-cvxopt (tests/unit/qp_reference.py), the contact constraints,
// fallbacks, warm start and allocation.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include "components/whole_body/contact_qp.h"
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

struct QpInstance {
  std::string name;
  Eigen::MatrixXd H, A;
  Eigen::VectorXd g, b, x;  // x: our solution
  double objective = 0;
  int active = 0;
};

// -- the solver against cvxopt ------------------------------------------------------

std::string temp_path(const char* tag) {
  return std::string(::testing::TempDir()) + "/skinwbc_qp_" + tag + "_" + std::to_string(::getpid()) + ".txt";
}

void write_instances(const std::string& path, const std::vector<QpInstance>& instances) {
  std::ofstream f(path);
  f.precision(17);
  f << instances.size() << "\n";
  for (const QpInstance& q : instances) {
    f << q.H.rows() << " " << q.A.rows() << "\n";
    for (int i = 0; i < q.H.rows(); ++i) {
      for (int j = 0; j < q.H.cols(); ++j) f << q.H(i, j) << " ";
      f << "\n";
    }
    for (int i = 0; i < q.g.size(); ++i) f << q.g(i) << " ";
    f << "\n";
    for (int i = 0; i < q.A.rows(); ++i) {
      for (int j = 0; j < q.A.cols(); ++j) f << q.A(i, j) << " ";
      f << "\n";
    }
    for (int i = 0; i < q.b.size(); ++i) f << q.b(i) << " ";
    f << "\n";
  }
}

// Generic strictly convex QPs with a known feasible point; the unconstrained
// minimum is pushed far out so that many constraints end up active.
std::vector<QpInstance> random_generic_instances(int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> size(2, 40);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<QpInstance> out;
  for (int k = 0; k < count; ++k) {
    QpInstance q;
    const int n = size(rng);
    const int p = std::max(1, static_cast<int>(n * (0.5 + 1.5 * u01(rng))));
    const Eigen::MatrixXd G = random_matrix(rng, n, n);
    q.H = G * G.transpose() / n + 0.1 * Eigen::MatrixXd::Identity(n, n);
    q.g = random_matrix(rng, n, 1, 5.0);
    q.A = random_matrix(rng, p, n);
    const Eigen::VectorXd x0 = random_matrix(rng, n, 1, 0.5);
    q.b = q.A * x0;
    for (int i = 0; i < p; ++i) q.b(i) -= (u01(rng) < 0.3 ? 0.0 : u01(rng));  // some tight at x0
    q.name = "generic " + std::to_string(k) + " (n " + std::to_string(n) + ", p " + std::to_string(p) + ")";
    out.push_back(q);
  }
  return out;
}

TEST(GoldfarbIdnaniQp, MatchesCvxoptOnRandomInstances) {
  const std::string python = SKINWBC_CVXOPT_PYTHON;
  if (python.empty()) GTEST_SKIP() << "no python3 with cvxopt found at configure time";

  std::vector<QpInstance> instances = random_generic_instances(60, 2024);
  for (QpInstance& q : instances) {
    GoldfarbIdnaniQp qp(static_cast<int>(q.H.rows()), static_cast<int>(q.A.rows()));
    q.x.resize(q.H.rows());
    const QpResult r = qp.solve(q.H, q.g, q.A, q.b, q.x);
    ASSERT_EQ(r.status, QpStatus::kOptimal) << q.name << ": " << to_string(r.status);
    q.objective = r.objective;
    q.active = r.active;
  }
  // The whole-body QP itself: the 34-DoF humanoid, desired COPs that push
  // the feet's COPs, friction and torque limits to their bounds.
  std::mt19937_64 rng(77);
  for (int k = 0; k < 15; ++k) {
    WboOptions wo;
    wo.regularization = 1e-4;  // cvxopt must pin the internal wrench down too
    ContactQpOptions co;
    co.torque_limit = Eigen::VectorXd::Constant(kNj, 25.0 + 5.0 * k);
    co.mu = 0.3 + 0.03 * k;
    ContactQp cqp(kNj, kNc, wo, co);
    cqp.set_foot_yaw(Eigen::Vector2d(0.1 * k, -0.05 * k));
    const Humanoid h = make_humanoid(500 + k);
    WboInput in = cqp.make_input();
    WboOutput out = cqp.make_output();
    fill_input(h, in);
    in.desired_acceleration = random_matrix(rng, kNu, 1, 1.0);
    in.desired_cop += random_matrix(rng, 2, 1, 0.15);
    ASSERT_EQ(cqp.solve(in, out), WboStatus::kOk) << k << ": " << to_string(out.status);
    QpInstance q;
    q.name = "humanoid " + std::to_string(k);
    q.H = cqp.wbo().quadratic().hessian;
    q.g = cqp.wbo().quadratic().gradient;
    q.A = cqp.constraint_matrix();
    q.b = cqp.constraint_bound();
    q.x.resize(kNj + kM);
    q.x << out.joint_torque, out.contact_wrenches;
    q.objective = cqp.last_qp().objective;
    q.active = out.active_constraints;
    instances.push_back(q);
  }

  const std::string in_path = temp_path("in"), out_path = temp_path("out");
  write_instances(in_path, instances);
  const std::string cmd = python + " " + SKINWBC_QP_REFERENCE_SCRIPT + " " + in_path + " " + out_path;
  const int rc = std::system(cmd.c_str());
  ASSERT_EQ(rc, 0) << cmd;
  std::ifstream f(out_path);
  ASSERT_TRUE(f.good()) << out_path;
  int with_active = 0, humanoid_with_active = 0, not_optimal = 0;
  double worst_x = 0, worst_obj = 0;
  for (const QpInstance& q : instances) {
    std::string status;
    double obj_ref = 0;
    f >> status >> obj_ref;
    Eigen::VectorXd x_ref(q.x.size());
    for (int i = 0; i < x_ref.size(); ++i) f >> x_ref(i);
    ASSERT_TRUE(f.good()) << "short reference output at " << q.name;
    // cvxopt says "unknown" when it stops short of the strict tolerances
    // qp_reference.py asks for; its point is then still compared below.
    EXPECT_TRUE(status == "optimal" || status == "unknown") << q.name << ": cvxopt " << status;
    if (status != "optimal") ++not_optimal;
    const double scale_x = std::max(1.0, x_ref.cwiseAbs().maxCoeff());
    const double scale_obj = std::max(1.0, std::abs(obj_ref));
    const double ex = (q.x - x_ref).cwiseAbs().maxCoeff() / scale_x;
    const double eo = std::abs(q.objective - obj_ref) / scale_obj;
    worst_x = std::max(worst_x, ex);
    worst_obj = std::max(worst_obj, eo);
    EXPECT_LT(ex, 1e-5) << q.name << ": x differs from cvxopt's";
    EXPECT_LT(eo, 1e-5) << q.name << ": objective " << q.objective << " vs cvxopt " << obj_ref;
    const Eigen::VectorXd slack = q.A * q.x - q.b;
    EXPECT_GT(slack.minCoeff(), -1e-8 * std::max(1.0, q.b.cwiseAbs().maxCoeff())) << q.name;
    if (q.active > 0) ++with_active;
    if (q.active > 0 && q.name.rfind("humanoid", 0) == 0) ++humanoid_with_active;
  }
  std::printf("%zu QPs vs cvxopt: %d with active constraints (%d of the humanoid's); worst relative |dx| %.2e, "
              "|d objective| %.2e; cvxopt short of its tolerance on %d\n",
              instances.size(), with_active, humanoid_with_active, worst_x, worst_obj, not_optimal);
  EXPECT_GE(static_cast<int>(instances.size()), 50);
  EXPECT_GE(with_active, 50);
  EXPECT_GE(humanoid_with_active, 10);
  std::remove(in_path.c_str());
  std::remove(out_path.c_str());
}

TEST(GoldfarbIdnaniQp, SmallKnownProblems) {
  // min ½‖x − c‖² s.t. x ≥ 0: x = max(c, 0), multipliers max(−c, 0).
  GoldfarbIdnaniQp qp(3, 3);
  const Eigen::Vector3d c(1.0, -2.0, 0.5);
  Eigen::VectorXd x(3);
  const QpResult r = qp.solve(Eigen::Matrix3d::Identity(), -c, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), x);
  ASSERT_EQ(r.status, QpStatus::kOptimal);
  EXPECT_LT((x - Eigen::Vector3d(1.0, 0.0, 0.5)).norm(), 1e-14);
  ASSERT_EQ(qp.active_set().size(), 1u);
  EXPECT_EQ(qp.active_set()[0], 1);
  EXPECT_NEAR(qp.multipliers()(0), 2.0, 1e-14);
  // Infeasible: x₀ ≥ 1 and −x₀ ≥ 0.
  Eigen::MatrixXd A(2, 3);
  A << 1, 0, 0, -1, 0, 0;
  const QpResult bad = qp.solve(Eigen::Matrix3d::Identity(), -c, A, Eigen::Vector2d(1.0, 0.0), x);
  EXPECT_EQ(bad.status, QpStatus::kInfeasible);
  // Not convex.
  EXPECT_EQ(qp.solve(-Eigen::Matrix3d::Identity(), -c, A, Eigen::Vector2d(1.0, 0.0), x).status, QpStatus::kNotConvex);
  // NaN.
  Eigen::Vector3d g_nan = -c;
  g_nan(1) = std::nan("");
  EXPECT_EQ(qp.solve(Eigen::Matrix3d::Identity(), g_nan, A, Eigen::Vector2d(1.0, 0.0), x).status,
            QpStatus::kNonFiniteInput);
  EXPECT_TRUE(x.allFinite());
  EXPECT_THROW(qp.solve(Eigen::Matrix2d::Identity(), -c, A, Eigen::Vector2d(1.0, 0.0), x), std::invalid_argument);
}

TEST(GoldfarbIdnaniQp, IterationLimitIsReported) {
  std::vector<QpInstance> v = random_generic_instances(1, 9);
  QpInstance& q = v[0];
  QpOptions o;
  o.max_iterations = 1;
  o.warm_start = false;
  GoldfarbIdnaniQp qp(static_cast<int>(q.H.rows()), static_cast<int>(q.A.rows()), o);
  Eigen::VectorXd x(q.H.rows());
  GoldfarbIdnaniQp full(static_cast<int>(q.H.rows()), static_cast<int>(q.A.rows()));
  ASSERT_GT(full.solve(q.H, q.g, q.A, q.b, x).iterations, 1);
  EXPECT_EQ(qp.solve(q.H, q.g, q.A, q.b, x).status, QpStatus::kIterationLimit);
}

// -- the contact QP ---------------------------------------------------------------

ContactQpOptions demanding_options() {
  ContactQpOptions o;
  o.torque_limit = Eigen::VectorXd::Constant(kNj, 30.0);
  o.mu = 0.4;
  return o;
}

TEST(ContactQp, MatchesTheAnalyticOptimumWhenNothingBinds) {
  const Humanoid h = make_humanoid(600);
  FloatingBaseWbo wbo(kNj, kNc);
  ContactQp cqp(kNj, kNc);
  WboInput in = wbo.make_input();
  WboOutput a = wbo.make_output(), q = cqp.make_output();
  fill_input(h, in);  // standing still, COP under the COM: well inside the soles
  ASSERT_EQ(wbo.solve(in, a), WboStatus::kOk);
  ASSERT_EQ(cqp.solve(in, q), WboStatus::kOk);
  EXPECT_EQ(q.active_constraints, 0);
  EXPECT_LT((q.joint_torque - a.joint_torque).norm(), 1e-9 * a.joint_torque.norm());
  EXPECT_LT((q.contact_wrenches - a.contact_wrenches).norm(), 1e-9 * a.contact_wrenches.norm());
  EXPECT_NEAR(q.objective, a.objective, 1e-12);
}

void expect_contact_constraints_hold(const Humanoid& h, const WboOutput& out, const ContactQpOptions& o,
                                     const Eigen::VectorXd& yaw) {
  const double tol = 1e-7;
  const double mu_in = o.mu / std::sqrt(2.0);
  for (int i = 0; i < kNc; ++i) {
    const Eigen::VectorXd f = out.contact_wrenches.segment(6 * i, 6);
    const Eigen::Matrix3d Rz = Eigen::AngleAxisd(yaw(i), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d F = Rz.transpose() * f.head<3>(), N = Rz.transpose() * f.tail<3>();
    EXPECT_GE(F.z(), o.min_normal_force - tol) << i;
    EXPECT_LE(std::abs(F.x()), mu_in * F.z() + tol) << i;
    EXPECT_LE(std::abs(F.y()), mu_in * F.z() + tol) << i;
    // COP (foot frame, relative to r_i) inside the sole.
    EXPECT_LE(std::abs(-N.y() / F.z()), o.sole_half_length_x + tol) << i;
    EXPECT_LE(std::abs(N.x() / F.z()), o.sole_half_length_y + tol) << i;
    EXPECT_LE(std::abs(N.z()), mu_in * std::min(o.sole_half_length_x, o.sole_half_length_y) * F.z() + tol) << i;
  }
  if (o.torque_limit.size() > 0) {
    for (int j = 0; j < kNj; ++j) EXPECT_LE(std::abs(out.joint_torque(j)), o.torque_limit(j) + tol) << j;
  }
  (void)h;
}

TEST(ContactQp, ConstraintsHoldWhereTheAnalyticOptimumBreaksThem) {
  std::mt19937_64 rng(12);
  const ContactQpOptions o = demanding_options();
  FloatingBaseWbo wbo(kNj, kNc);
  ContactQp cqp(kNj, kNc, {}, o);
  const Eigen::Vector2d yaw(0.3, -0.2);
  cqp.set_foot_yaw(yaw);
  int analytic_violations = 0;
  for (int k = 0; k < 10; ++k) {
    const Humanoid h = make_humanoid(700 + k);
    WboInput in = cqp.make_input();
    WboOutput a = wbo.make_output(), out = cqp.make_output();
    fill_input(h, in);
    in.desired_acceleration = random_matrix(rng, kNu, 1, 2.0);
    in.desired_cop += Eigen::Vector2d(0.25, 0.0);  // far in front of the toes
    ASSERT_EQ(wbo.solve(in, a), WboStatus::kOk);
    ASSERT_EQ(cqp.solve(in, out), WboStatus::kOk) << to_string(out.status);
    Eigen::VectorXd xa(kNj + kM);
    xa << a.joint_torque, a.contact_wrenches;
    if ((cqp.constraint_matrix() * xa - cqp.constraint_bound()).minCoeff() < -1e-3) ++analytic_violations;
    EXPECT_GT(out.active_constraints, 0);
    expect_contact_constraints_hold(h, out, o, yaw);
    EXPECT_GE(out.objective, a.objective - 1e-9);  // constraints cannot lower the cost
    EXPECT_TRUE(out.acceleration.allFinite());
  }
  EXPECT_EQ(analytic_violations, 10);
}

TEST(ContactQp, SoleRectangleTurnsWithTheFoot) {
  ContactQpOptions o;  // lx = 0.10, ly = 0.05
  ContactQp cqp(kNj, kNc, {}, o);
  auto feasible_cop = [&](const Eigen::Vector2d& cop_world) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(kNj + kM);
    for (int i = 0; i < kNc; ++i) x(kNj + 6 * i + 2) = 100.0;
    const Eigen::Vector3d p(cop_world.x(), cop_world.y(), 0.0), F(0.0, 0.0, 100.0);
    x.segment<3>(kNj + 3) = p.cross(F);  // foot 0's COP at r_0 + p
    return (cqp.constraint_matrix() * x - cqp.constraint_bound()).minCoeff() >= -1e-12;
  };
  EXPECT_TRUE(feasible_cop({0.09, 0.0}));
  EXPECT_FALSE(feasible_cop({0.0, 0.09}));
  cqp.set_foot_yaw(Eigen::Vector2d(EIGEN_PI / 2, 0.0));  // foot 0's x axis along world y
  EXPECT_FALSE(feasible_cop({0.09, 0.0}));
  EXPECT_TRUE(feasible_cop({0.0, 0.09}));
  EXPECT_THROW(cqp.set_foot_yaw(Eigen::Vector3d::Zero()), std::invalid_argument);
}

TEST(ContactQp, WarmStartReusesTheActiveSet) {
  std::mt19937_64 rng(13);
  ContactQp cqp(kNj, kNc, {}, demanding_options());
  const Humanoid h = make_humanoid(800);
  WboInput in = cqp.make_input();
  WboOutput first = cqp.make_output(), second = cqp.make_output();
  fill_input(h, in);
  in.desired_acceleration = random_matrix(rng, kNu, 1, 2.0);
  in.desired_cop += Eigen::Vector2d(0.25, 0.05);
  ASSERT_EQ(cqp.solve(in, first), WboStatus::kOk);
  in.desired_cop(0) += 1e-4;  // the next cycle, barely moved
  ASSERT_EQ(cqp.solve(in, second), WboStatus::kOk);
  std::printf("active %d: %d iterations cold, %d warm\n", first.active_constraints, first.qp_iterations,
              second.qp_iterations);
  EXPECT_GT(first.active_constraints, 0);
  EXPECT_LE(second.qp_iterations, first.qp_iterations);
}

TEST(ContactQp, IterationLimitAndBadInputGiveTheFallback) {
  ContactQpOptions o = demanding_options();
  o.qp.max_iterations = 2;
  ContactQp cqp(kNj, kNc, {}, o);
  const Humanoid h = make_humanoid(900);
  WboInput in = cqp.make_input();
  WboOutput out = cqp.make_output();
  fill_input(h, in);
  in.desired_cop += Eigen::Vector2d(0.25, 0.0);
  in.fallback_torque = Eigen::VectorXd::Constant(kNj, 1.5);
  EXPECT_EQ(cqp.solve(in, out), WboStatus::kQpIterationLimit);
  EXPECT_EQ(out.joint_torque, in.fallback_torque);
  EXPECT_EQ(out.contact_wrenches.norm(), 0.0);
  ContactQp ok(kNj, kNc, {}, demanding_options());
  in.mass_matrix(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ok.solve(in, out), WboStatus::kNonFiniteInput);
  EXPECT_EQ(out.joint_torque, in.fallback_torque);
  EXPECT_TRUE(out.acceleration.allFinite());
  fill_input(h, in);
  in.contact_jacobian.row(7) = in.contact_jacobian.row(1);
  EXPECT_EQ(ok.solve(in, out), WboStatus::kSingularJacobian);
  EXPECT_TRUE(out.joint_torque.allFinite());
  ContactQpOptions bad;
  bad.torque_limit = Eigen::VectorXd::Constant(3, 1.0);
  EXPECT_THROW(ContactQp(kNj, kNc, {}, bad), std::invalid_argument);
  bad = ContactQpOptions{};
  bad.mu = 0.0;
  EXPECT_THROW(ContactQp(kNj, kNc, {}, bad), std::invalid_argument);
}

TEST(ContactQp, SolveAllocatesNothing) {
  std::mt19937_64 rng(14);
  ContactQp cqp(kNj, kNc, {}, demanding_options());
  const Humanoid h = make_humanoid(950);
  WboInput in = cqp.make_input();
  WboOutput out = cqp.make_output();
  fill_input(h, in);
  in.desired_acceleration = random_matrix(rng, kNu, 1, 2.0);
  in.desired_cop += Eigen::Vector2d(0.25, 0.0);
  in.dt = 0.002;
  ASSERT_EQ(cqp.solve(in, out), WboStatus::kOk);
  constexpr int kCalls = 500;
  double sink = 0;
  std::size_t allocations = 0;
  const auto t0 = std::chrono::steady_clock::now();
  {
    test::AllocationGuard guard;
    for (int k = 0; k < kCalls; ++k) {
      in.desired_cop(1) = 0.05 * std::sin(0.01 * k);
      cqp.solve(in, out);
      sink += out.joint_torque(0);
    }
    allocations = guard.count();
  }
  const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / kCalls;
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(out.status, WboStatus::kOk);
  EXPECT_TRUE(std::isfinite(sink));
  std::printf("ContactQp::solve (nu = 34, 2 feet, %d active, %d iterations, warm): %.1f us per call\n",
              out.active_constraints, out.qp_iterations, us);
  RecordProperty("solve_us", std::to_string(us));
}

}  // namespace
}  // namespace skinwbc::whole_body
