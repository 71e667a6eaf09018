// Unit tests of the allocation-free RNEA (sim/arm_rnea.h) against the
// Simbody model it must reproduce (sim/arm_model.h).

#include "sim/arm_rnea.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <string>

#include "sim/arm_model.h"
#include "tests/support/alloc_counter.h"

namespace skinwbc::sim {
namespace {

using Vec = ArmModel::Vec;
using RVec = ArmRnea::Vector;

// Tolerance of the brief: the two implementations must agree to rounding.
constexpr double kTol = 1e-9;  // N m

RVec to_eigen(const Vec& v) { return Eigen::Map<const RVec>(v.data()); }

double max_abs_diff(const Vec& a, const RVec& b) {
  double m = 0;
  for (int i = 0; i < kArmDof; ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

// Masses and inertias scaled as id_model_main scales them (mass_scale); the
// rotor inertia is a joint property and stays.
ArmParams mass_scaled(double s) {
  ArmParams p = icub_left_arm();
  scale_link_masses(p, s);
  return p;
}

// Random state: q anywhere in (and a little beyond) the joint range — the
// ID is defined everywhere — and fast motion, so C(q, q̇) q̇ matters.
struct RandomState {
  explicit RandomState(std::uint64_t seed) : rng(seed) {}
  void draw(const ArmParams& p, Vec& q, Vec& qd, Vec& qdd) {
    for (int i = 0; i < kArmDof; ++i) {
      const JointParams& j = p.joints[i];
      std::uniform_real_distribution<double> uq(j.q_min - 0.3, j.q_max + 0.3);
      q[i] = uq(rng);
      qd[i] = 4.0 * normal(rng);
      qdd[i] = 20.0 * normal(rng);
    }
  }
  std::mt19937_64 rng;
  std::normal_distribution<double> normal{0.0, 1.0};
};

void expect_agrees_with_simbody(const ArmParams& params, std::uint64_t seed, int samples) {
  const ArmModel model(params);
  const ArmRnea rnea(params);
  RandomState rs(seed);
  double worst = 0, largest = 0;
  for (int k = 0; k < samples; ++k) {
    Vec q, qd, qdd;
    rs.draw(params, q, qd, qdd);
    const Vec ref = model.inverse_dynamics(q, qd, qdd);
    RVec tau;
    rnea.compute(to_eigen(q), to_eigen(qd), to_eigen(qdd), tau);
    const double d = max_abs_diff(ref, tau);
    worst = std::max(worst, d);
    for (double t : ref) largest = std::max(largest, std::abs(t));
    ASSERT_LT(d, kTol) << "sample " << k << ": q = " << to_eigen(q).transpose()
                       << ", qd = " << to_eigen(qd).transpose()
                       << ", qdd = " << to_eigen(qdd).transpose() << "; simbody "
                       << to_eigen(ref).transpose() << ", rnea " << tau.transpose();
  }
  // The test means something only if the torques are far from zero.
  EXPECT_GT(largest, 2.0);
  ::testing::Test::RecordProperty("worst_abs_diff_Nm", std::to_string(worst));
  std::printf("seed %llu: worst |tau_rnea - tau_simbody| = %.3g N m (largest |tau| %.3g N m)\n",
              static_cast<unsigned long long>(seed), worst, largest);
}

TEST(ArmRnea, AgreesWithSimbodyInverseDynamicsOnRandomStates) {
  expect_agrees_with_simbody(icub_left_arm(), 1, 2000);
}

TEST(ArmRnea, AgreesWithSimbodyWithOtherSeeds) {
  for (std::uint64_t seed : {7u, 42u, 12345u}) expect_agrees_with_simbody(icub_left_arm(), seed, 300);
}

TEST(ArmRnea, AgreesWithSimbodyWithMassScaledParams) {
  for (double s : {0.5, 1.2, 3.0}) {
    SCOPED_TRACE("mass_scale " + std::to_string(s));
    expect_agrees_with_simbody(mass_scaled(s), 3, 500);
  }
}

TEST(ArmRnea, AgreesWithSimbodyWithoutRotorsAndWithOtherGravity) {
  // Exercises the terms one at a time: no rotor inertia, gravity along
  // another axis; the friction coefficient must have no effect at all.
  ArmParams p = icub_left_arm();
  for (JointParams& j : p.joints) {
    j.rotor_inertia = 0;
    j.viscous_friction = 5.0;
  }
  p.gravity = {1.0, -3.0, -9.0};
  expect_agrees_with_simbody(p, 11, 500);
}

TEST(ArmRnea, GravityOnlyMatchesSimbodyGravityTorque) {
  const ArmParams p = icub_left_arm();
  const ArmModel model(p);
  const ArmRnea rnea(p);
  RandomState rs(5);
  for (int k = 0; k < 500; ++k) {
    Vec q, qd, qdd;
    rs.draw(p, q, qd, qdd);
    const Vec g = model.gravity_torque(q);
    RVec tau_g, tau_full;
    rnea.gravity_torque(to_eigen(q), tau_g);
    ASSERT_LT(max_abs_diff(g, tau_g), kTol) << "sample " << k;
    rnea.compute(to_eigen(q), RVec::Zero(), RVec::Zero(), tau_full);
    ASSERT_EQ(tau_g, tau_full);
  }
  // At the home posture the shoulder carries the arm: far from zero.
  RVec g0;
  rnea.gravity_torque(to_eigen(p.q0), g0);
  EXPECT_GT(g0.cwiseAbs().maxCoeff(), 1.0);
}

TEST(ArmRnea, MassMatrixColumnsAndZeroGravityAtRest) {
  // With gravity off and q̇ = 0, τ = M(q) e_i is column i of Simbody's M(q).
  ArmParams p = icub_left_arm();
  p.gravity = {0, 0, 0};
  const ArmModel model(p);
  const ArmRnea rnea(p);
  const Vec q{-0.4, 0.7, 0.3, 1.1};
  const auto M = model.mass_matrix(q);
  for (int c = 0; c < kArmDof; ++c) {
    RVec tau;
    rnea.compute(to_eigen(q), RVec::Zero(), RVec::Unit(c), tau);
    for (int r = 0; r < kArmDof; ++r) EXPECT_NEAR(tau[r], M[kArmDof * r + c], 1e-12);
  }
  RVec tau0;
  rnea.compute(to_eigen(q), RVec::Zero(), RVec::Zero(), tau0);
  EXPECT_EQ(tau0, RVec::Zero());
}

TEST(ArmRnea, RawArrayOverloadMatchesEigenOverload) {
  const ArmRnea rnea(icub_left_arm());
  const double q[kArmDof] = {-0.3, 0.5, 0.1, 0.8};
  const double qd[kArmDof] = {0.4, -0.2, 1.0, 0.5};
  const double qdd[kArmDof] = {2.0, -1.0, 3.0, 0.5};
  double tau[kArmDof];
  rnea.compute(q, qd, qdd, tau);
  RVec t;
  rnea.compute(Eigen::Map<const RVec>(q), Eigen::Map<const RVec>(qd), Eigen::Map<const RVec>(qdd), t);
  for (int i = 0; i < kArmDof; ++i) EXPECT_EQ(tau[i], t[i]);
}

TEST(ArmRnea, ComputeAllocatesNothing) {
  const ArmParams p = icub_left_arm();
  const ArmRnea rnea(p);
  RVec q = to_eigen(p.q0), qd(0.3, -0.2, 0.5, 0.1), qdd(1.0, 2.0, -1.0, 0.5), tau;
  double raw_tau[kArmDof];
  double sink = 0;
  test::AllocationGuard guard;
  for (int k = 0; k < 1000; ++k) {
    q[0] += 1e-4;
    rnea.compute(q, qd, qdd, tau);
    rnea.compute(q.data(), qd.data(), qdd.data(), raw_tau);
    rnea.gravity_torque(q, tau);
    sink += tau[0] + raw_tau[1];
  }
  const std::size_t allocations = guard.count();
  EXPECT_EQ(allocations, 0u) << "allocations in 3000 calls";
  EXPECT_TRUE(std::isfinite(sink));
  RecordProperty("allocations_per_compute", std::to_string(allocations / 3000.0));
}

TEST(ArmRnea, ReportsSimbodyInverseDynamicsAllocations) {
  // The reason ArmRnea exists: record (not assert) what the Simbody path
  // allocates per call.
  const ArmParams p = icub_left_arm();
  const ArmModel model(p);
  const Vec qd{0.3, -0.2, 0.5, 0.1}, qdd{1.0, 2.0, -1.0, 0.5};
  (void)model.inverse_dynamics(p.q0, qd, qdd);  // warm-up
  test::AllocationGuard guard;
  (void)model.inverse_dynamics(p.q0, qd, qdd);
  const std::size_t allocations = guard.count();
  RecordProperty("simbody_allocations_per_call", std::to_string(allocations));
  std::printf("ArmModel::inverse_dynamics: %zu allocations per call\n", allocations);
}

TEST(ArmRnea, RejectsBadParamsNamingTheField) {
  ArmParams p = icub_left_arm();
  p.links[2].mass = -1;
  try {
    ArmRnea r(p);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("links[2].mass"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace skinwbc::sim
