// Unit tests of the humanoid plant (sim/humanoid/humanoid_model.h): Atlas v4
// standing on compliant ground under joint PD with static compensation from
// the controller-side model, its sensors, pushes and input checks.

#include "sim/humanoid/humanoid_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <stdexcept>

#include "sim/humanoid/humanoid_dynamics.h"
#include "tests/unit/humanoid_stand_controller.h"

namespace skinwbc::sim {
namespace {

using Vector = Eigen::VectorXd;
using Vector6 = Eigen::Matrix<double, 6, 1>;
constexpr double kDt = 1e-3;  // the 1 kHz control period

using testing::StandController;  // tests/unit/humanoid_stand_controller.h

const Eigen::Vector3d kGravity(0, 0, -9.81);

TEST(HumanoidModel, AtlasPlantMatchesTheControllerModel) {
  HumanoidModel plant;
  HumanoidDynamics dyn(plant.robot(), {});
  EXPECT_EQ(plant.n_joints(), 28);
  EXPECT_EQ(plant.joint_names(), dyn.joint_names());
  EXPECT_NEAR(plant.total_mass(), plant.robot().total_mass(), 1e-9);
  EXPECT_DOUBLE_EQ(plant.torque_limits()[plant.joint_index("l_leg_kny")], 246.0);
  // Initial stance: knees bent, feet flat at the ground, pelvis upright.
  EXPECT_NEAR(plant.joint_positions()[plant.joint_index("r_leg_kny")], 0.7, 1e-12);
  EXPECT_TRUE(plant.base_orientation().toRotationMatrix().isIdentity(1e-9));
  for (const char* foot : {"l_foot", "r_foot"}) {
    const Eigen::Isometry3d X = plant.link_pose(foot);
    EXPECT_TRUE(X.linear().isIdentity(1e-9)) << foot;
    const double sole_z = (X * Eigen::Vector3d(0.048, 0, -0.081119)).z();
    EXPECT_LT(sole_z, 0.0) << foot;  // slightly in the ground: carrying the weight
    EXPECT_GT(sole_z, -3e-3) << foot;
  }
  const double fz = plant.foot_contact(Foot::kLeft).force.z() + plant.foot_contact(Foot::kRight).force.z();
  EXPECT_NEAR(fz, plant.total_mass() * 9.81, 0.05 * plant.total_mass() * 9.81);
}

TEST(HumanoidModel, StandsFiveSecondsUnderPdAndItsSensorsAreConsistent) {
  HumanoidModel plant;
  StandController control(plant);
  const double z0 = plant.base_position().z();
  const Eigen::Vector3d lfoot0 = plant.link_pose("l_foot").translation();
  const Eigen::Vector3d rfoot0 = plant.link_pose("r_foot").translation();
  const double mg = plant.total_mass() * 9.81;

  double fz_mean = 0;
  int fz_samples = 0;
  double plant_seconds = 0, plant_cpu_seconds = 0;
  using Clock = std::chrono::steady_clock;
  auto cpu_now = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
  };
  for (int k = 0; k < 5000; ++k) {
    const Vector& tau = control.torque(plant);
    const auto t0 = Clock::now();
    const double c0 = cpu_now();
    plant.step(tau, kDt);
    plant_cpu_seconds += cpu_now() - c0;
    plant_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    if (k >= 4000) {  // settled: the last second
      fz_mean += plant.foot_contact(Foot::kLeft).force.z() + plant.foot_contact(Foot::kRight).force.z();
      ++fz_samples;
    }
  }
  EXPECT_NEAR(plant.time(), 5.0, 1e-9);
  const double drop = z0 - plant.base_position().z();
  const double slide_l = (plant.link_pose("l_foot").translation() - lfoot0).head<2>().norm();
  const double slide_r = (plant.link_pose("r_foot").translation() - rfoot0).head<2>().norm();
  std::printf("[ plant    ] 5 s standing: pelvis drop %.2f mm, foot slide L %.2f mm R %.2f mm, "
              "tilt %.3f rad\n",
              1e3 * drop, 1e3 * slide_l, 1e3 * slide_r,
              Eigen::AngleAxisd(plant.base_orientation()).angle());
  std::printf("[ timing   ] HumanoidModel step(1 ms): %.1f us wall (%.1f us thread CPU) per step, "
              "real-time factor %.2f wall, %.2f CPU (max_step %.2g s, RK3)\n",
              1e6 * plant_seconds / 5000, 1e6 * plant_cpu_seconds / 5000, 5.0 / plant_seconds,
              5.0 / plant_cpu_seconds, plant.params().max_step);
  EXPECT_LT(std::abs(drop), 0.03);
  EXPECT_LT(slide_l, 0.01);
  EXPECT_LT(slide_r, 0.01);
  EXPECT_TRUE(plant.foot_contact(Foot::kLeft).in_contact);
  EXPECT_TRUE(plant.foot_contact(Foot::kRight).in_contact);
  // Settled: the ground carries the weight.
  fz_mean /= fz_samples;
  EXPECT_NEAR(fz_mean, mg, 0.02 * mg);
  // The COPs lie under the soles.
  for (Foot f : {Foot::kLeft, Foot::kRight}) {
    const Eigen::Isometry3d X = plant.link_pose(f == Foot::kLeft ? "l_foot" : "r_foot");
    const Eigen::Vector3d cop_in_foot = X.inverse() * plant.foot_contact(f).cop;
    EXPECT_LT(std::abs(cop_in_foot.x() - 0.048), 0.13);
    EXPECT_LT(std::abs(cop_in_foot.y()), 0.0625);
  }

  // Ankle F/T truth (foot on talus at the ankle, foot frame) = the ground's
  // wrench on the foot + the foot's weight, both about the ankle, when the
  // foot is at rest (Newton-Euler of the foot with zero acceleration).
  for (Foot f : {Foot::kLeft, Foot::kRight}) {
    const std::string name = f == Foot::kLeft ? "l_foot" : "r_foot";
    const Eigen::Isometry3d X = plant.link_pose(name);
    const UrdfLink& foot = plant.robot().require_link(name, "test");
    const HumanoidModel::FootContact& c = plant.foot_contact(f);
    const Eigen::Vector3d ankle = X.translation();
    const Eigen::Vector3d weight = foot.mass * kGravity;
    const Eigen::Vector3d force_w = c.force + weight;
    const Eigen::Vector3d moment_w =
        c.moment_at_cop + (c.cop - ankle).cross(c.force) + (X * foot.com - ankle).cross(weight);
    const Vector6& ft = plant.ankle_ft_truth(f);
    const Eigen::Vector3d force_f = X.linear().transpose() * force_w;
    const Eigen::Vector3d moment_f = X.linear().transpose() * moment_w;
    EXPECT_LT((ft.head<3>() - force_f).norm(), 0.01 * mg) << name << ": " << ft.transpose() << " vs "
                                                          << force_f.transpose();
    EXPECT_LT((ft.tail<3>() - moment_f).norm(), 0.5) << name << ": " << ft.transpose() << " vs "
                                                     << moment_f.transpose();
    EXPECT_GT(ft[2], 0.3 * mg);  // the foot pushes up on the leg
    // Measured = truth + bias (0) + noise of the configured size.
    EXPECT_LT((plant.ankle_ft(f) - ft).head<3>().cwiseAbs().maxCoeff(), 6 * plant.params().ankle_ft_force_noise_std);
  }
}

TEST(HumanoidModel, AnImpulseInFreeFallChangesTheComVelocityByImpulseOverMass) {
  HumanoidParams p;
  p.gravity = 0;
  p.initial_height_offset = 0.5;  // floating 0.5 m above the ground: no contact
  HumanoidModel plant(p);
  EXPECT_FALSE(plant.foot_contact(Foot::kLeft).in_contact);
  const Vector zero = Vector::Zero(plant.n_joints());
  const Eigen::Vector3d force(150, -40, 0);
  const double duration = 0.0503;  // not a multiple of the 0.5 ms internal step
  plant.push("utorso", force, Eigen::Vector3d(0.1, 0, 0.3), duration);
  EXPECT_EQ(plant.active_pushes(), 1);
  for (int k = 0; k < 80; ++k) plant.step(zero, kDt);
  EXPECT_EQ(plant.active_pushes(), 0);
  const Eigen::Vector3d expected = force * duration / plant.total_mass();
  EXPECT_LT((plant.com_velocity() - expected).norm(), 1e-6 * expected.norm() + 1e-9)
      << plant.com_velocity().transpose() << " vs " << expected.transpose();

  // A persistent external force accelerates the COM at F / m until cleared.
  const Eigen::Vector3d v0 = plant.com_velocity();
  plant.set_external_force("r_hand", Eigen::Vector3d(0, 0, 80), Eigen::Vector3d::Zero());
  for (int k = 0; k < 20; ++k) plant.step(zero, kDt);
  plant.clear_external_force();
  for (int k = 0; k < 20; ++k) plant.step(zero, kDt);
  const Eigen::Vector3d dv = plant.com_velocity() - v0;
  EXPECT_NEAR(dv.z(), 80 * 0.020 / plant.total_mass(), 1e-9);
  EXPECT_LT(dv.head<2>().norm(), 1e-9);
}

TEST(HumanoidModel, APushMovesThePelvisInThePushDirection) {
  for (const Eigen::Vector3d& dir : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, -1, 0)}) {
    HumanoidModel pushed;
    HumanoidModel still;
    StandController c1(pushed), c2(still);
    for (int k = 0; k < 300; ++k) {  // settle
      pushed.step(c1.torque(pushed), kDt);
      still.step(c2.torque(still), kDt);
    }
    pushed.push("utorso", 150.0 * dir, Eigen::Vector3d::Zero(), 0.1);  // 15 N s
    const Eigen::Vector3d p0 = pushed.base_position();
    for (int k = 0; k < 150; ++k) {
      pushed.step(c1.torque(pushed), kDt);
      still.step(c2.torque(still), kDt);
    }
    const Eigen::Vector3d moved = (pushed.base_position() - p0) - (still.base_position() - p0);
    EXPECT_GT(moved.dot(dir), 0.005) << "pelvis moved " << moved.transpose();
    EXPECT_GT(moved.dot(dir), 3 * (moved - moved.dot(dir) * dir).norm()) << moved.transpose();
  }
}

TEST(HumanoidModel, UnknownBodiesAndBadInputsThrowNamingTheField) {
  HumanoidModel plant;
  try {
    plant.push("l_toe", Eigen::Vector3d(1, 0, 0), Eigen::Vector3d::Zero(), 0.1);
    ADD_FAILURE() << "no throw";
  } catch (const UrdfError& e) {
    EXPECT_NE(std::string(e.what()).find("link 'l_toe' named in HumanoidModel::push body is not in the URDF"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(plant.set_external_force("nose", Eigen::Vector3d(1, 0, 0), Eigen::Vector3d::Zero()), UrdfError);
  EXPECT_THROW(plant.push("pelvis", Eigen::Vector3d(1, 0, 0), Eigen::Vector3d::Zero(), 0.0), std::invalid_argument);
  EXPECT_THROW(plant.push("pelvis", Eigen::Vector3d(NAN, 0, 0), Eigen::Vector3d::Zero(), 0.1), std::invalid_argument);
  EXPECT_EQ(plant.active_pushes(), 0);

  Vector tau = Vector::Zero(plant.n_joints());
  tau[5] = NAN;
  try {
    plant.step(tau, kDt);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tau[5] (" + plant.joint_names()[5] + ")"), std::string::npos) << e.what();
  }
  EXPECT_THROW(plant.step(Vector::Zero(27), kDt), std::invalid_argument);
  EXPECT_THROW(plant.step(Vector::Zero(28), 0.0), std::invalid_argument);
  EXPECT_DOUBLE_EQ(plant.time(), 0.0);

  // Torques are clamped to the URDF effort limits.
  tau.setConstant(1e4);
  plant.step(tau, kDt);
  EXPECT_TRUE(plant.applied_torque().isApprox(plant.torque_limits()));

  HumanoidParams p;
  p.contact_stiffness = -1;
  try {
    HumanoidModel bad(p);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("HumanoidParams.contact_stiffness must be finite and > 0 Pa, got -1"),
              std::string::npos)
        << e.what();
  }
  p = {};
  p.initial_joint_angles["l_knee"] = 0.3;
  EXPECT_THROW(HumanoidModel bad(p), UrdfError);
  p = {};
  p.initial_joint_angles["l_leg_kny"] = -0.3;  // knee range [0, 2.356]
  try {
    HumanoidModel bad(p);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("initial_joint_angles[l_leg_kny] must be finite and in the URDF range"),
              std::string::npos)
        << e.what();
  }
  p = {};
  p.urdf_path = "/nonexistent/atlas.urdf";
  EXPECT_THROW(HumanoidModel bad(p), UrdfError);
  p = {};
  p.feet.right_link = "r_hoof";
  EXPECT_THROW(HumanoidModel bad(p), UrdfError);
}

TEST(HumanoidModel, DeterministicForAFixedSeedAndNoisyAsConfigured) {
  auto run = [](std::uint64_t seed, int steps) {
    HumanoidParams p;
    p.seed = seed;
    auto plant = std::make_unique<HumanoidModel>(p);
    StandController c(*plant);
    plant->push("pelvis", Eigen::Vector3d(0, 50, 0), Eigen::Vector3d::Zero(), 0.05);
    for (int k = 0; k < steps; ++k) plant->step(c.torque(*plant), kDt);
    return plant;
  };
  const auto a = run(42, 200);
  const auto b = run(42, 200);
  const auto c = run(43, 200);
  EXPECT_EQ(a->encoder_positions(), b->encoder_positions());  // bitwise
  EXPECT_EQ(a->joint_positions(), b->joint_positions());
  EXPECT_EQ(a->ankle_ft(Foot::kLeft), b->ankle_ft(Foot::kLeft));
  EXPECT_NE(a->encoder_positions(), c->encoder_positions());

  // Encoder and torque-sensor noise have the configured standard deviation.
  double se = 0, st = 0;
  int n = 0;
  for (int k = 0; k < 100; ++k) {
    a->step(Vector::Zero(28), kDt);
    se += (a->encoder_positions() - a->joint_positions()).squaredNorm();
    st += (a->joint_torque_sensors() - a->joint_torques()).squaredNorm();
    n += 28;
  }
  EXPECT_NEAR(std::sqrt(se / n), a->params().encoder_noise_std, 0.1 * a->params().encoder_noise_std);
  EXPECT_NEAR(std::sqrt(st / n), a->params().torque_noise_std, 0.1 * a->params().torque_noise_std);
  // τ_J = τ − b q̇ (zero command here).
  EXPECT_LT((a->joint_torques() + 0.1 * a->joint_velocities()).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace skinwbc::sim
