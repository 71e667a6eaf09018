// Unit tests of the Simbody arm model (sim/arm_model.h) and the iCub
// parameters (sim/arm_params.h).

#include "sim/arm_model.h"

#include <gtest/gtest.h>

#include <Simbody.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace skinwbc::sim {
namespace {

using Vec = ArmModel::Vec;
constexpr double kDt = 1e-3;

double max_abs_diff(const Vec& a, const Vec& b) {
  double m = 0;
  for (int i = 0; i < kArmDof; ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

ArmParams frictionless() {
  ArmParams p = icub_left_arm();
  for (JointParams& j : p.joints) j.viscous_friction = 0;
  return p;
}

// Expects `fn` to throw std::invalid_argument whose message contains `field`.
template <typename Fn>
void expect_invalid(Fn fn, const std::string& field) {
  try {
    fn();
    ADD_FAILURE() << "no exception; expected one naming " << field;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos)
        << "message \"" << e.what() << "\" does not name " << field;
  }
}

// Plain standard-DH forward kinematics, independent of the Simbody frames.
SimTK::Transform dh(const DhParams& d, double q) {
  const double th = q + d.offset;
  const double ct = std::cos(th), st = std::sin(th);
  const double ca = std::cos(d.alpha), sa = std::sin(d.alpha);
  const SimTK::Mat33 R(ct, -st * ca, st * sa,  //
                       st, ct * ca, -ct * sa,  //
                       0, sa, ca);
  return SimTK::Transform(SimTK::Rotation(R, true), SimTK::Vec3(ct * d.a, st * d.a, d.d));
}

TEST(ArmParams, IcubLeftArmIsValidAndPlausible) {
  const ArmParams p = icub_left_arm();
  EXPECT_NO_THROW(validate(p));
  EXPECT_STREQ(ArmParams::joint_names()[0], "shoulder_pitch");
  EXPECT_STREQ(ArmParams::joint_names()[3], "elbow");
  double mass = 0;
  for (const LinkParams& l : p.links) mass += l.mass;
  // iDyn's left arm: 0.13 + 0.178 + 0.894 + (0.074 + 0.525 + 0.214) kg.
  EXPECT_NEAR(mass, 2.015, 1e-9);
  EXPECT_NEAR(p.links[3].mass, 0.813, 1e-12);
  // The left shoulder (DH frame 0's origin, d0 along the base z axis) sits
  // on the robot's left (root y < 0) and above the waist.
  const double d0 = p.dh[0].d;
  const double shoulder_y = p.base.p[1] + d0 * p.base.R[5];
  const double shoulder_z = p.base.p[2] + d0 * p.base.R[8];
  EXPECT_NEAR(shoulder_y, -0.110, 0.005);
  EXPECT_NEAR(shoulder_z, 0.175, 0.005);
}

TEST(ArmModel, BuildsAtQ0AtRest) {
  const ArmParams p = icub_left_arm();
  ArmModel m(p);
  EXPECT_EQ(m.dof(), 4);
  EXPECT_EQ(m.time(), 0.0);
  EXPECT_EQ(m.position(), p.q0);
  EXPECT_EQ(m.velocity(), Vec{});
  EXPECT_EQ(m.params().links[2].mass, p.links[2].mass);
}

TEST(ArmModel, BodyFramesAreTheDhFrames) {
  const ArmParams p = icub_left_arm();
  ArmModel m(p);
  const Vec qs[] = {p.q0, {0.0, 0.0, 0.0, 0.1}, {-1.2, 1.5, 0.9, 1.6}, {0.05, 2.5, -0.5, 0.3}};
  for (const Vec& q : qs) {
    m.reset(q, {});
    const SimTK::State& s = m.state();
    SimTK::Transform X = SimTK::Transform(
        SimTK::Rotation(SimTK::Mat33(p.base.R[0], p.base.R[1], p.base.R[2], p.base.R[3],
                                     p.base.R[4], p.base.R[5], p.base.R[6], p.base.R[7],
                                     p.base.R[8]),
                        true),
        SimTK::Vec3(p.base.p[0], p.base.p[1], p.base.p[2]));
    for (int i = 0; i < kArmDof; ++i) {
      X = X * dh(p.dh[i], q[i]);
      const SimTK::Transform& X_sim = m.link(i).getBodyTransform(s);
      EXPECT_LT((X_sim.p() - X.p()).norm(), 1e-12) << "link " << i;
      EXPECT_LT((X_sim.R().asMat33() - X.R().asMat33()).norm(), 1e-12) << "link " << i;
    }
  }
}

TEST(ArmModel, GravityTorqueHoldsTheArmStill) {
  const ArmParams p = icub_left_arm();
  ArmModel m(p);
  const Vec g = m.gravity_torque(p.q0);
  // Not trivially zero: the arm is loaded at q0.
  EXPECT_GT(std::abs(g[0]) + std::abs(g[1]), 0.5);
  m.set_torque(g);
  double worst = 0;
  for (int k = 0; k < 1000; ++k) {
    m.step(kDt);
    worst = std::max(worst, max_abs_diff(m.position(), p.q0));
  }
  EXPECT_NEAR(m.time(), 1.0, 1e-12);
  EXPECT_LT(worst, 1e-4);
}

TEST(ArmModel, ZeroTorqueLetsTheArmFall) {
  const ArmParams p = icub_left_arm();
  ArmModel m(p);
  m.set_torque({});
  for (int k = 0; k < 1000; ++k) m.step(kDt);
  EXPECT_GT(max_abs_diff(m.position(), p.q0), 0.05);
}

TEST(ArmModel, GravityTorqueIsTheGradientOfPotentialEnergy) {
  ArmParams p = icub_left_arm();
  ArmModel m(p);
  const Vec q = {-0.7, 0.9, 0.4, 1.1};
  const Vec g = m.gravity_torque(q);
  constexpr double kEps = 1e-6;
  for (int i = 0; i < kArmDof; ++i) {
    Vec qp = q, qm = q;
    qp[i] += kEps;
    qm[i] -= kEps;
    m.reset(qp, {});
    const double vp = m.potential_energy();
    m.reset(qm, {});
    const double vm = m.potential_energy();
    EXPECT_NEAR(g[i], (vp - vm) / (2 * kEps), 1e-6) << ArmParams::kJointNames[i];
  }
}

TEST(ArmModel, InverseDynamicsAtRestIsGravityTorque) {
  ArmModel m(icub_left_arm());
  const Vec q = {-0.3, 0.4, 0.2, 0.9};
  EXPECT_LT(max_abs_diff(m.inverse_dynamics(q, {}, {}), m.gravity_torque(q)), 1e-14);
}

TEST(ArmModel, InverseDynamicsMatchesForwardDynamics) {
  ArmModel m(frictionless());
  const Vec q = {-0.6, 0.7, 0.3, 1.0};
  const Vec qd = {0.8, -0.5, 1.2, -0.9};
  const Vec qdd_des = {2.0, -3.0, 4.0, -1.5};
  const Vec tau = m.inverse_dynamics(q, qd, qdd_des);
  m.reset(q, qd);
  m.set_torque(tau);
  // Exact: Simbody's forward dynamics at this state.
  EXPECT_LT(max_abs_diff(m.acceleration(), qdd_des), 1e-9);
  // Numerical: the rate change over one small step. qdd drifts within the
  // step at the jerk (O(10^2) rad/s^3 here) times h / 2 ~ 5e-4 rad/s^2.
  constexpr double kH = 1e-5;
  m.step(kH);
  const Vec qd1 = m.velocity();
  Vec qdd_num;
  for (int i = 0; i < kArmDof; ++i) qdd_num[i] = (qd1[i] - qd[i]) / kH;
  EXPECT_LT(max_abs_diff(qdd_num, qdd_des), 5e-3);
}

TEST(ArmModel, InverseDynamicsPlusFrictionMatchesForwardDynamicsWithFriction) {
  const ArmParams p = icub_left_arm();
  ArmModel m(p);
  ASSERT_GT(p.joints[0].viscous_friction, 0);
  const Vec q = {-0.6, 0.7, 0.3, 1.0};
  const Vec qd = {0.8, -0.5, 1.2, -0.9};
  const Vec qdd_des = {-1.0, 2.5, 0.5, 3.0};
  Vec tau = m.inverse_dynamics(q, qd, qdd_des);
  for (int i = 0; i < kArmDof; ++i) tau[i] += p.joints[i].viscous_friction * qd[i];
  m.reset(q, qd);
  m.set_torque(tau);
  EXPECT_LT(max_abs_diff(m.acceleration(), qdd_des), 1e-9);
}

TEST(ArmModel, MassMatrixIsSymmetricPositiveDefiniteAndGivesKineticEnergy) {
  ArmModel m(icub_left_arm());
  const Vec q = {-0.4, 0.6, -0.2, 0.8};
  const Vec qd = {0.3, -0.7, 0.5, 1.1};
  const auto M = m.mass_matrix(q);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(M[4 * r + c], M[4 * c + r], 1e-15);
  }
  // Cholesky succeeds (all pivots > 0) <=> SPD.
  double L[4][4] = {};
  for (int j = 0; j < 4; ++j) {
    double d = M[4 * j + j];
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    ASSERT_GT(d, 0.0) << "pivot " << j;
    L[j][j] = std::sqrt(d);
    for (int i = j + 1; i < 4; ++i) {
      double v = M[4 * i + j];
      for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k];
      L[i][j] = v / L[j][j];
    }
  }
  double ke = 0;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) ke += 0.5 * qd[r] * M[4 * r + c] * qd[c];
  }
  m.reset(q, qd);
  EXPECT_NEAR(m.kinetic_energy(), ke, 1e-14);
}

TEST(ArmModel, RotorInertiaActsAsJointArmature) {
  ArmParams bare = icub_left_arm();
  for (JointParams& j : bare.joints) j.rotor_inertia = 0;
  constexpr double kJ = 0.02;
  ArmParams on0 = bare, on1 = bare;
  on0.joints[0].rotor_inertia = kJ;
  on1.joints[1].rotor_inertia = kJ;
  const Vec q = {-0.4, 0.9, 0.3, 1.2};
  const auto m_bare = ArmModel(bare).mass_matrix(q);
  const auto m_on0 = ArmModel(on0).mass_matrix(q);
  const auto m_on1 = ArmModel(on1).mass_matrix(q);
  for (int k = 0; k < kArmDof * kArmDof; ++k) {
    // Joint 0: exactly J on M00. Joint 1: exactly J on M11, plus the disk's
    // transverse J/2 swung by joint 0 (z_{-1} is perpendicular to z_0).
    const double d0 = (k == 0) ? kJ : 0.0;
    const double d1 = (k == 5) ? kJ : (k == 0) ? kJ / 2 : 0.0;
    EXPECT_NEAR(m_on0[k] - m_bare[k], d0, 1e-15) << "M[" << k << "]";
    EXPECT_NEAR(m_on1[k] - m_bare[k], d1, 1e-15) << "M[" << k << "]";
  }
}

TEST(ArmModel, StaysStableAtTheShoulderGimbalPostureUnderDiscreteDamping) {
  // Roll = 90° aligns the pitch and yaw axes; spinning them against each
  // other moves only the small shoulder links. A 1 kHz zero-order-hold
  // damping law (the sim's watchdog) must still calm it down.
  const ArmParams p = icub_left_arm();
  ArmModel m(p);
  m.reset({-0.5, 1.5708, 0.0, 0.8}, {3.0, 0.0, -3.0, 0.0});
  const double ke0 = m.kinetic_energy();
  const Vec d = {2.0, 2.0, 1.0, 1.0};
  for (int k = 0; k < 1000; ++k) {
    Vec tau = m.gravity_torque(m.position());
    const Vec qd = m.velocity();
    for (int i = 0; i < kArmDof; ++i) tau[i] -= d[i] * qd[i];
    m.set_torque(tau);
    m.step(kDt);
    ASSERT_LT(max_abs_diff(m.velocity(), Vec{}), 10.0) << "step " << k;
  }
  EXPECT_LT(m.kinetic_energy(), 1e-3 * ke0);
}

TEST(ArmModel, EnergyIsConservedWithoutFrictionGravityOrLimits) {
  ArmParams p = frictionless();
  p.gravity = {0, 0, 0};
  ArmModel m(p);
  m.reset(p.q0, {0.3, -0.2, 0.4, 0.3});
  const double e0 = m.kinetic_energy() + m.potential_energy();
  ASSERT_GT(e0, 1e-4);
  double worst = 0;
  for (int k = 0; k < 1000; ++k) {
    m.step(kDt);
    const Vec q = m.position();
    for (int i = 0; i < kArmDof; ++i) {
      ASSERT_GT(q[i], p.joints[i].q_min);
      ASSERT_LT(q[i], p.joints[i].q_max);
    }
    worst = std::max(worst, std::abs(m.kinetic_energy() + m.potential_energy() - e0));
  }
  EXPECT_LT(worst / e0, 1e-6);
}

TEST(ArmModel, EnergyIsConservedUnderGravityWithoutFriction) {
  ArmParams p = frictionless();
  for (JointParams& j : p.joints) {  // a free 4-DoF pendulum: no stop is hit
    j.q_min = -20;
    j.q_max = 20;
  }
  ArmModel m(p);
  m.reset(p.q0, {0.5, -0.3, 0.8, 1.0});
  const double e0 = m.kinetic_energy() + m.potential_energy();
  const double swing = m.kinetic_energy() + 2.015 * 9.81 * 0.3;  // energy scale, J
  double worst = 0;
  for (int k = 0; k < 1000; ++k) {
    m.step(kDt);
    worst = std::max(worst, std::abs(m.kinetic_energy() + m.potential_energy() - e0));
  }
  EXPECT_GT(max_abs_diff(m.position(), p.q0), 0.3);  // it really swung
  EXPECT_LT(worst / swing, 1e-5);
}

TEST(ArmModel, FrictionDissipatesEnergy) {
  ArmParams p = icub_left_arm();
  p.gravity = {0, 0, 0};
  ArmModel m(p);
  m.reset(p.q0, {0.3, -0.2, 0.4, 0.3});
  double e_prev = m.kinetic_energy();
  for (int k = 0; k < 200; ++k) {
    m.step(kDt);
    const double e = m.kinetic_energy() + m.potential_energy();
    EXPECT_LE(e, e_prev + 1e-12);
    e_prev = e;
  }
}

TEST(ArmModel, IsBitwiseDeterministic) {
  const ArmParams p = icub_left_arm();
  ArmModel a(p), b(p);
  auto run = [](ArmModel& m, int steps) {
    for (int k = 0; k < steps; ++k) {
      Vec tau = m.gravity_torque(m.position());
      for (int i = 0; i < kArmDof; ++i) tau[i] += 2.0 * std::sin(0.013 * k * (i + 1));
      m.set_torque(tau);
      m.step(kDt);
    }
  };
  run(a, 1500);
  run(b, 1500);
  const Vec qa = a.position(), qb = b.position();
  const Vec va = a.velocity(), vb = b.velocity();
  EXPECT_EQ(std::memcmp(qa.data(), qb.data(), sizeof(qa)), 0);
  EXPECT_EQ(std::memcmp(va.data(), vb.data(), sizeof(va)), 0);
  EXPECT_EQ(a.time(), b.time());
  // And reset() really restarts: a rerun on `a` reproduces `b` bit for bit.
  a.reset(p.q0, {});
  EXPECT_EQ(a.time(), 0.0);
  run(a, 1500);
  const Vec qa2 = a.position();
  EXPECT_EQ(std::memcmp(qa2.data(), qb.data(), sizeof(qa2)), 0);
}

TEST(ArmModel, JointLimitsHoldAgainstFullTorque) {
  const ArmParams p = icub_left_arm();
  for (int joint = 0; joint < kArmDof; ++joint) {
    for (int dir : {-1, +1}) {
      ArmModel m(p);
      const JointParams& j = p.joints[joint];
      const double limit = dir > 0 ? j.q_max : j.q_min;
      double worst = 0;  // deepest penetration past the limit, rad
      for (int k = 0; k < 1000; ++k) {
        // Hold the other joints roughly with gravity compensation; push this
        // one with the full torque rating.
        Vec tau = m.gravity_torque(m.position());
        tau[joint] = dir * j.tau_max;
        m.set_torque(tau);
        m.step(kDt);
        worst = std::max(worst, dir * (m.position()[joint] - limit));
      }
      const double final_pen = dir * (m.position()[joint] - limit);
      SCOPED_TRACE(std::string(ArmParams::kJointNames[joint]) + (dir > 0 ? " up" : " down"));
      EXPECT_GT(final_pen, 0.0);  // it did get pushed into the stop
      // Static penetration ~ tau_max / k = 0.02 rad plus the gravity load.
      EXPECT_LT(final_pen, 0.03);
      // The transient when it slams in at full torque stays small as well.
      EXPECT_LT(worst, 0.1);
    }
  }
}

TEST(ArmModel, StepAdvancesExactlyDtWithSubsteps) {
  ArmSimOptions opt;
  opt.max_step = 1e-3;
  ArmModel m(icub_left_arm(), opt);
  m.step(2.5e-3);  // three substeps of 0.8333 ms
  EXPECT_EQ(m.time(), 2.5e-3);
  m.step(1e-3);
  EXPECT_EQ(m.time(), 2.5e-3 + 1e-3);
}

TEST(ArmModel, JointTorqueIsMotorTorqueMinusFriction) {
  const ArmParams p = icub_left_arm();
  ArmModel m(p);
  const Vec qd = {0.5, -1.0, 2.0, -0.25};
  m.reset(p.q0, qd);
  const Vec tau = {1.0, -2.0, 0.5, 0.25};
  m.set_torque(tau);
  EXPECT_EQ(m.torque(), tau);
  const Vec tj = m.joint_torque();
  for (int i = 0; i < kArmDof; ++i) {
    EXPECT_DOUBLE_EQ(tj[i], tau[i] - p.joints[i].viscous_friction * qd[i]);
  }
  m.reset(p.q0, {});
  EXPECT_EQ(m.torque(), Vec{});  // reset clears the command
}

TEST(ArmModel, BadParametersThrowNamingTheField) {
  {
    ArmParams p = icub_left_arm();
    p.links[2].mass = -1.0;
    expect_invalid([&] { ArmModel m(p); }, "links[2].mass");
  }
  {
    ArmParams p = icub_left_arm();
    p.links[0].mass = 0.0;
    expect_invalid([&] { ArmModel m(p); }, "links[0].mass");
  }
  {
    ArmParams p = icub_left_arm();
    p.links[1].inertia.xy = 1.0;  // |Ixy| >> Ixx, Iyy: indefinite
    expect_invalid([&] { ArmModel m(p); }, "links[1].inertia");
  }
  {
    ArmParams p = icub_left_arm();
    p.links[3].inertia = {1e-3, 1e-3, 5e-3, 0, 0, 0};  // SPD but not physical
    expect_invalid([&] { ArmModel m(p); }, "links[3].inertia");
  }
  {
    ArmParams p = icub_left_arm();
    p.q0[3] = 0.0;  // elbow limit is 5.5 deg
    expect_invalid([&] { ArmModel m(p); }, "q0[3]");
  }
  {
    ArmParams p = icub_left_arm();
    p.joints[0].q_max = p.joints[0].q_min - 0.1;
    expect_invalid([&] { ArmModel m(p); }, "joints[0].q_max");
  }
  {
    ArmParams p = icub_left_arm();
    p.joints[2].tau_max = 0.0;
    expect_invalid([&] { ArmModel m(p); }, "joints[2].tau_max");
  }
  {
    ArmParams p = icub_left_arm();
    p.joints[1].viscous_friction = -0.1;
    expect_invalid([&] { ArmModel m(p); }, "joints[1].viscous_friction");
  }
  {
    ArmParams p = icub_left_arm();
    p.joints[3].limit_stiffness = 0.0;
    expect_invalid([&] { ArmModel m(p); }, "joints[3].limit_stiffness");
  }
  {
    ArmParams p = icub_left_arm();
    p.gravity[2] = std::nan("");
    expect_invalid([&] { ArmModel m(p); }, "gravity[2]");
  }
  {
    ArmParams p = icub_left_arm();
    p.base.R[0] = 2.0;
    expect_invalid([&] { ArmModel m(p); }, "base.R");
  }
  {
    ArmSimOptions opt;
    opt.max_step = 0.0;
    expect_invalid([&] { ArmModel m(icub_left_arm(), opt); }, "max_step");
  }
}

TEST(ArmModel, BadRuntimeInputsThrow) {
  ArmModel m(icub_left_arm());
  expect_invalid([&] { m.step(0.0); }, "dt");
  expect_invalid([&] { m.step(-1e-3); }, "dt");
  expect_invalid([&] { m.set_torque({0, std::nan(""), 0, 0}); }, "tau[1]");
  expect_invalid([&] { m.reset({0, 0, 0, 3.0}, {}); }, "q0[3]");
  expect_invalid([&] { m.reset({-0.5, 0.5, 0, 1.0}, {0, 0, INFINITY, 0}); }, "qd0[2]");
  EXPECT_THROW(m.link(4), std::out_of_range);
}

TEST(ArmModel, TopologySeamAcceptsNewForceElements) {
  const ArmParams p = icub_left_arm();
  ArmModel m(p);
  for (int k = 0; k < 10; ++k) m.step(kDt);
  const Vec q = m.position();
  const double t = m.time();
  // A later issue adds e.g. contact or sensor elements through the seam.
  SimTK::Force::MobilityConstantForce extra(m.upd_forces(), m.forearm(), 0, 0.0);
  m.finalize_topology();
  EXPECT_EQ(m.position(), q);
  EXPECT_EQ(m.time(), t);
  EXPECT_NO_THROW(m.step(kDt));
  EXPECT_EQ(&m.upper_arm(), &m.link(2));
}

}  // namespace
}  // namespace skinwbc::sim
