// Unit tests of the controller-side humanoid model (sim/humanoid/
// humanoid_dynamics.h) on Atlas v4: the terms of Yamane eq. (3) and the
// contact kinematics of eq. (2), each checked against an independent route
// (inverse dynamics, finite differences, physics).

#include "sim/humanoid/humanoid_dynamics.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include "tests/support/alloc_counter.h"

namespace skinwbc::sim {
namespace {

using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;

// One robot description for all tests (parsing is the slow part).
const RobotDescription& atlas() {
  static const RobotDescription r = load_urdf(kDefaultAtlasUrdf);
  return r;
}

struct State {
  Eigen::Vector3d p, w, v;
  Eigen::Quaterniond quat;
  Vector q, qd;

  void apply(HumanoidDynamics& d) const { d.set_state(p, quat, w, v, q, qd); }

  // The state after moving along u = (w, v, qd) for time e (u held).
  State advanced(double e) const {
    State s = *this;
    s.p = p + e * v;
    const double speed = w.norm();
    const Eigen::Quaterniond dq(speed > 0 ? Eigen::AngleAxisd(speed * e, w / speed)
                                          : Eigen::AngleAxisd(0, Eigen::Vector3d::UnitX()));
    s.quat = (dq * quat).normalized();  // ω is in the world frame: R(e) = exp(e[ω]) R
    s.q = q + e * qd;
    return s;
  }

  Vector u() const {
    Vector out(6 + q.size());
    out << w, v, qd;
    return out;
  }
};

// A random state: joints inside their limits, a tilted pelvis, fast motion.
State random_state(const HumanoidDynamics& d, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  State s;
  s.p = Eigen::Vector3d(0.3 * n(rng), 0.3 * n(rng), 0.9 + 0.1 * n(rng));
  s.quat = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized()));
  s.w = Eigen::Vector3d(n(rng), n(rng), n(rng));
  s.v = Eigen::Vector3d(n(rng), n(rng), n(rng));
  const int nj = d.n_joints();
  s.q.resize(nj);
  s.qd.resize(nj);
  for (int i = 0; i < nj; ++i) {
    const UrdfJoint& j = atlas().joints[d.tree().joint_urdf[i]];
    std::uniform_real_distribution<double> uq(j.lower, j.upper);
    s.q[i] = uq(rng);
    s.qd[i] = 2.0 * n(rng);
  }
  return s;
}

HumanoidDynamics make(double mass_scale = 1.0, Eigen::Vector3d com_offset = Eigen::Vector3d::Zero()) {
  HumanoidDynamicsOptions o;
  o.mass_scale = mass_scale;
  o.com_offset = com_offset;
  return HumanoidDynamics(atlas(), o);
}

// Rotation vector of R (log map).
Eigen::Vector3d log_rotation(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

TEST(HumanoidDynamics, AtlasHas28JointsAnd34Velocities) {
  HumanoidDynamics d = make();
  EXPECT_EQ(d.n_joints(), 28);
  EXPECT_EQ(d.nu(), 34);
  EXPECT_NEAR(d.total_mass(), atlas().total_mass(), 1e-9);
  EXPECT_EQ(d.joint_names().front(), "back_bkz");  // tree order from the pelvis
  EXPECT_EQ(d.joint_index("l_leg_kny"), d.joint_index("l_leg_hpy") + 1);
  EXPECT_THROW(d.joint_index("hokuyo_joint"), UrdfError);  // locked, not actuated
}

TEST(HumanoidDynamics, MassMatrixIsSymmetricPositiveDefiniteAndMatchesInverseDynamics) {
  HumanoidDynamics d = make();
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    random_state(d, rng).apply(d);
    const Matrix M = d.mass_matrix();
    ASSERT_EQ(M.rows(), 34);
    EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-12 * M.cwiseAbs().maxCoeff());
    const Eigen::SelfAdjointEigenSolver<Matrix> eig(M);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
    // The base's linear block is the total mass times the identity.
    EXPECT_TRUE((M.block<3, 3>(3, 3).isApprox(d.total_mass() * Eigen::Matrix3d::Identity(), 1e-12)));
    // M e_i = ID(e_i) − ID(0): columns from the inverse dynamics operator.
    const Vector id0 = d.inverse_dynamics(Vector::Zero(34));
    EXPECT_LT((id0 - d.bias()).cwiseAbs().maxCoeff(), 1e-12);
    for (int i = 0; i < 34; ++i) {
      const Vector col = d.inverse_dynamics(Vector::Unit(34, i)) - id0;
      EXPECT_LT((col - M.col(i)).cwiseAbs().maxCoeff(), 1e-9) << "column " << i;
    }
  }
}

TEST(HumanoidDynamics, BiasAtZeroVelocityIsGravityAndGravityHoldsTheWeight) {
  HumanoidDynamics d = make();
  std::mt19937_64 rng(11);
  State s = random_state(d, rng);
  s.apply(d);
  const Vector c_plus_g = d.bias();
  const Vector g = d.gravity();
  EXPECT_GT((c_plus_g - g).norm(), 1.0);  // moving: Coriolis/centrifugal terms matter
  s.w.setZero();
  s.v.setZero();
  s.qd.setZero();
  s.apply(d);
  EXPECT_LT((d.bias() - d.gravity()).cwiseAbs().maxCoeff(), 1e-9);
  // The base's linear rows hold the weight: +m g along z; its angular rows
  // are the weight's moment about the pelvis origin, (p − c) × (0, 0, m g)...
  const Vector g0 = d.gravity();
  const double mg = d.total_mass() * 9.81;
  EXPECT_NEAR(g0[3], 0.0, 1e-9);
  EXPECT_NEAR(g0[4], 0.0, 1e-9);
  EXPECT_NEAR(g0[5], mg, 1e-9 * mg);
  const Eigen::Vector3d lever = d.com_position() - s.p;
  const Eigen::Vector3d moment = lever.cross(Eigen::Vector3d(0, 0, mg));
  EXPECT_LT((g0.head<3>() - moment).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(HumanoidDynamics, ContactJacobianAndBiasMatchFiniteDifferences) {
  HumanoidDynamics d = make();
  std::mt19937_64 rng(3);
  const double e = 1e-6;
  for (Foot foot : {Foot::kLeft, Foot::kRight}) {
    const State s = random_state(d, rng);
    const std::string link = foot == Foot::kLeft ? "l_foot" : "r_foot";
    s.advanced(e).apply(d);
    const Eigen::Vector3d p_plus = d.contact_point(foot);
    const Eigen::Matrix3d R_plus = d.link_pose(link).linear();
    const Vector Ju_plus = d.contact_jacobian(foot) * s.u();
    s.advanced(-e).apply(d);
    const Eigen::Vector3d p_minus = d.contact_point(foot);
    const Eigen::Matrix3d R_minus = d.link_pose(link).linear();
    const Vector Ju_minus = d.contact_jacobian(foot) * s.u();
    s.apply(d);
    const Vector Ju = d.contact_jacobian(foot) * s.u();
    const Eigen::Vector3d v_fd = (p_plus - p_minus) / (2 * e);
    const Eigen::Vector3d w_fd = log_rotation(R_plus * R_minus.transpose()) / (2 * e);
    EXPECT_LT((Ju.head<3>() - v_fd).norm(), 1e-6 * (1 + v_fd.norm())) << Ju.head<3>().transpose() << " vs "
                                                                       << v_fd.transpose();
    EXPECT_LT((Ju.tail<3>() - w_fd).norm(), 1e-6 * (1 + w_fd.norm()));
    // The contact point is the sole centre.
    const Eigen::Vector3d sole = d.link_pose(link) * Eigen::Vector3d(0.048, 0, -0.081119);
    EXPECT_LT((d.contact_point(foot) - sole).norm(), 1e-12);
    // J̇ u = d/dt (J u) along the motion with u held.
    const Vector jdot_u_fd = (Ju_plus - Ju_minus) / (2 * e);
    const Vector jdot_u = d.contact_jacobian_bias(foot);
    EXPECT_LT((jdot_u - jdot_u_fd).norm(), 1e-5 * (1 + jdot_u_fd.norm()))
        << jdot_u.transpose() << "\nvs " << jdot_u_fd.transpose();
    EXPECT_GT(jdot_u.norm(), 1e-2);  // not trivially zero at this speed
  }
}

TEST(HumanoidDynamics, ComJacobianMatchesFiniteDifferencesAndComVelocity) {
  HumanoidDynamics d = make();
  std::mt19937_64 rng(5);
  const State s = random_state(d, rng);
  const double e = 1e-6;
  s.advanced(e).apply(d);
  const Eigen::Vector3d c_plus = d.com_position();
  s.advanced(-e).apply(d);
  const Eigen::Vector3d c_minus = d.com_position();
  s.apply(d);
  const Eigen::Vector3d v_fd = (c_plus - c_minus) / (2 * e);
  const Eigen::Vector3d v_j = d.com_jacobian() * s.u();
  EXPECT_LT((v_j - v_fd).norm(), 1e-6 * (1 + v_fd.norm()));
  EXPECT_LT((d.com_velocity() - v_j).norm(), 1e-9);
  // J_com's base-linear block is the identity (translating the robot moves its COM).
  EXPECT_TRUE((d.com_jacobian().block<3, 3>(0, 3).isApprox(Eigen::Matrix3d::Identity(), 1e-12)));
}

TEST(HumanoidDynamics, MassScaleScalesMAndGLinearlyComOffsetShiftsTheCom) {
  HumanoidDynamics d1 = make();
  const Eigen::Vector3d offset(0.01, -0.02, 0.005);
  HumanoidDynamics d2 = make(1.3, offset);
  std::mt19937_64 rng(9);
  State s = random_state(d1, rng);
  s.w.setZero();
  s.v.setZero();
  s.qd.setZero();
  s.apply(d1);
  s.apply(d2);
  EXPECT_NEAR(d2.total_mass(), 1.3 * d1.total_mass(), 1e-9);
  EXPECT_TRUE(d2.mass_matrix().isApprox(1.3 * d1.mass_matrix(), 1e-12));
  EXPECT_TRUE(d2.gravity().isApprox(1.3 * d1.gravity(), 1e-12));
  EXPECT_LT((d2.com_position() - d1.com_position() - offset).norm(), 1e-12);
  EXPECT_TRUE(d2.com_jacobian().isApprox(d1.com_jacobian(), 1e-12));
}

TEST(HumanoidDynamics, SoleCornersInWorldAndInThePelvisFrame) {
  HumanoidDynamics d = make();
  std::mt19937_64 rng(13);
  random_state(d, rng).apply(d);
  const Eigen::Isometry3d X_WP = d.link_pose("pelvis");
  const Eigen::Isometry3d X_WF = d.link_pose("r_foot");
  const auto world = d.sole_corners_world(Foot::kRight);
  const auto base = d.sole_corners_base(Foot::kRight);
  const Eigen::Vector3d expected[4] = {{0.178, 0.0624435, -0.081119},
                                       {0.178, -0.0624435, -0.081119},
                                       {-0.082, -0.0624435, -0.081119},
                                       {-0.082, 0.0624435, -0.081119}};
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT((world[i] - X_WF * expected[i]).norm(), 1e-12) << i;
    EXPECT_LT((X_WP * base[i] - world[i]).norm(), 1e-12) << i;
  }
  EXPECT_THROW(d.link_pose("l_toe"), UrdfError);
}

TEST(HumanoidDynamics, BadInputsThrowNamingTheField) {
  HumanoidDynamics d = make();
  const Eigen::Vector3d z = Eigen::Vector3d::Zero();
  const Eigen::Quaterniond I = Eigen::Quaterniond::Identity();
  const Vector q = Vector::Zero(28);
  auto message = [&](auto&& f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message([&] { d.set_state(z, I, z, z, Vector::Zero(27), q); }).find("q must have 28 entries, got 27"),
            std::string::npos);
  Vector bad = q;
  bad[3] = std::nan("");
  EXPECT_NE(message([&] { d.set_state(z, I, z, z, q, bad); }).find("qd[3]"), std::string::npos);
  EXPECT_NE(message([&] { d.set_state(z, Eigen::Quaterniond(2, 0, 0, 0), z, z, q, q); }).find("base_quat"),
            std::string::npos);
  HumanoidDynamicsOptions o;
  o.mass_scale = 0;
  EXPECT_THROW(HumanoidDynamics(atlas(), o), std::invalid_argument);
  o = {};
  o.feet.left_link = "l_toe";
  try {
    HumanoidDynamics(atlas(), o);
    ADD_FAILURE() << "no throw";
  } catch (const UrdfError& e) {
    EXPECT_NE(std::string(e.what()).find("link 'l_toe' named in HumanoidDynamicsOptions.feet.left_link"),
              std::string::npos)
        << e.what();
  }
}

TEST(HumanoidDynamics, TimingAndAllocations) {
  HumanoidDynamics d = make();
  std::mt19937_64 rng(1);
  const State s = random_state(d, rng);
  s.apply(d);
  d.mass_matrix();
  d.bias();
  d.gravity();
  d.com_jacobian();
  d.contact_jacobian(Foot::kLeft);
  d.contact_jacobian_bias(Foot::kLeft);
  // Our code adds no allocation; Simbody's operators allocate small
  // temporaries internally (calcM ~1e2 blocks, the others a few). Guard
  // that set_state and the COM are allocation-free and that the rest does
  // not grow from call to call.
  {
    test::AllocationGuard guard;
    s.apply(d);
    d.com_position();
    d.com_velocity();
    EXPECT_EQ(guard.count(), 0u) << "set_state and the COM must not allocate";
  }
  auto allocations = [&] {
    test::AllocationGuard guard;
    d.mass_matrix();
    d.bias();
    d.gravity();
    d.contact_jacobian(Foot::kLeft);
    d.contact_jacobian_bias(Foot::kLeft);
    d.com_jacobian();
    return guard.count();
  };
  const std::size_t first = allocations();
  EXPECT_EQ(allocations(), first);
  EXPECT_LT(first, 400u);
  std::size_t m_allocs = 0;
  {
    test::AllocationGuard guard;
    d.mass_matrix();
    m_allocs = guard.count();
  }
  constexpr int kReps = 2000;
  using Clock = std::chrono::steady_clock;
  auto time_us = [&](auto&& f) {
    const auto t0 = Clock::now();
    for (int i = 0; i < kReps; ++i) f();
    return std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / kReps;
  };
  const double t_state = time_us([&] { s.apply(d); });
  const double t_m = time_us([&] { d.mass_matrix(); });
  const double t_b = time_us([&] { d.bias(); });
  const double t_j = time_us([&] { d.contact_jacobian(Foot::kLeft); });
  const double t_c = time_us([&] { d.com_jacobian(); });
  std::printf("[ timing   ] HumanoidDynamics (34 dof): set_state %.1f us, mass_matrix %.1f us, bias %.1f us, "
              "contact_jacobian %.1f us, com_jacobian %.1f us; Simbody-internal allocations: %zu per query set, %zu in calcM\n",
              t_state, t_m, t_b, t_j, t_c, first, m_allocs);
}

}  // namespace
}  // namespace skinwbc::sim
