// Unit tests of the humanoid's right-forearm obstacle, skin and arm F/T
// (sim/humanoid/humanoid_model.h, sim/humanoid/forearm_sensors.h): Atlas
// stands under joint PD in the teapot's spout pose and its elbow opens into
// a bottle on the stand beside it; without an obstacle the skin shows only
// its false positives; the default plant has no obstacle body and the
// sensors do not perturb it.

#include "sim/humanoid/forearm_sensors.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include <Simbody.h>

#include "sim/humanoid/humanoid_dynamics.h"
#include "sim/humanoid/humanoid_model.h"
#include "tests/support/alloc_counter.h"
#include "tests/unit/humanoid_stand_controller.h"

namespace skinwbc::sim {
namespace {

using Vector = Eigen::VectorXd;
using Vector6 = Eigen::Matrix<double, 6, 1>;
constexpr double kDt = 1e-3;

using testing::StandController;  // tests/unit/humanoid_stand_controller.h

// The teapot's spout pose (deploy/motions/teapot.motion at t = 5 s): right
// arm out to the side, forearm pointing up.
HumanoidParams spout_pose() {
  HumanoidParams p;
  p.initial_joint_angles["r_arm_shx"] = 0.25;
  p.initial_joint_angles["r_arm_elx"] = -1.4;
  return p;
}

Eigen::Vector3d eig(const Vec3& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

TEST(HumanoidSkin, ElbowOpeningIntoABottleActivatesTheSkinFacingItAndLoadsTheArmFt) {
  HumanoidParams p = spout_pose();
  // The arm's 1 L bottle, but 20 kg so that it stays on its stand while
  // the forearm leans on it (the push is held, not a sweep).
  // Placed for this push, not the teapot sweep's default: inner face at
  // y = −0.77 m (4 cm outside the spout pose's wrist), on a 1.25 m stand,
  // so that the opening elbow presses the skinned middle of the forearm.
  ObstacleParams bottle = place_beside_atlas_right_arm(water_bottle_1l());
  bottle.mass = 20.0;
  bottle.position_xy = {0.20, -0.77 - bottle.radius};
  p.obstacle = bottle;
  p.obstacle_stand_height = 1.25;
  HumanoidModel plant(p);
  ASSERT_TRUE(plant.has_obstacle());
  ForearmSensors sensors(plant);
  StandController ctl(plant);
  const int elx = plant.joint_index("r_arm_elx");

  // 0.2 s still at the spout pose (clear of the bottle), then the elbow
  // target opens by 0.3 rad over 0.4 s (the forearm swings out, towards the
  // s = 0.7 pose of the sweep) and is held 0.3 s.
  bool touched_early = false;
  std::size_t allocs = 0;
  for (int k = 0; k < 900; ++k) {
    const double t = k * kDt;
    const double ramp = std::clamp((t - 0.2) / 0.4, 0.0, 1.0);
    ctl.set_target(elx, -1.4 + 0.3 * ramp);
    plant.step(ctl.torque(plant), kDt);
    {
      test::AllocationGuard guard;  // the contact query, skin and F/T
      sensors.sample(kDt);
      allocs += guard.count();
    }
    if (t < 0.2 && sensors.contact_truth().mask != 0) touched_early = true;
  }
  EXPECT_FALSE(touched_early) << "the spout pose should clear the bottle";
  EXPECT_EQ(allocs, 0u);

  const ContactInfo& c = sensors.contact();
  ASSERT_TRUE(c.in_contact);
  const ForearmContactTruth& truth = sensors.contact_truth();
  EXPECT_EQ(truth.mask, 1u);
  EXPECT_EQ(truth.n_obstacles, 1u);
  EXPECT_GT(truth.normal_force, 5.0);
  // The bottle held still: it was leaned on, not shoved away or tipped.
  const Eigen::Isometry3d X_bottle = plant.obstacle_pose();
  EXPECT_NEAR(X_bottle.translation().y(), bottle.position_xy[1], 0.02);
  EXPECT_GT(X_bottle.linear()(2, 2), 0.98);

  // Skin: the taxel under the contact responds far above its baseline; every
  // taxel with noticeable pressure faces the bottle (outward normal against
  // the contact normal, which points from the bottle into the forearm).
  const SkinModel& skin = sensors.skin();
  const int j0 = skin.nearest_taxel(c.point_in_forearm_frame);
  EXPECT_GT(sensors.taxels()[j0], skin.baseline(j0) + 60) << "taxel " << j0;
  const Eigen::Vector3d n_S = eig(c.normal_in_forearm_frame);
  int pressed = 0;
  for (int j = 0; j < ForearmSensors::kNumTaxels; ++j) {
    if (skin.pressure(j) < 20) continue;
    ++pressed;
    EXPECT_GT(-eig(skin.normal(j)).dot(n_S), 0.5) << "taxel " << j << " pressed but not facing the bottle";
  }
  EXPECT_GE(pressed, 3);
  EXPECT_LT(pressed, ForearmSensors::kNumTaxels / 4);
  // The region faces the bottle in the world too: outwards (−y).
  const Eigen::Vector3d n_world = plant.forearm_skin_pose().linear() * eig(skin.normal(j0));
  EXPECT_LT(n_world.y(), -0.5) << n_world.transpose();

  // Arm F/T: quasi-static, so the distal part's wrench on the rest is its
  // weight plus the contact force: R_GS f_S − m_d g ≈ F_contact.
  const Eigen::Matrix3d R_GS = plant.link_pose(p.arm_ft_link).linear();
  Eigen::Vector3d f_S(sensors.ft_truth()[0], sensors.ft_truth()[1], sensors.ft_truth()[2]);
  const Eigen::Vector3d weight(0, 0, -9.81 * plant.arm_ft_distal_mass());
  const Eigen::Vector3d from_ft = R_GS * f_S - weight;
  const Eigen::Vector3d F_c = eig(truth.force);
  std::printf("contact %.2f N (%.2f %.2f %.2f), F/T minus weight (%.2f %.2f %.2f), distal %.2f kg, %d taxels\n",
              truth.normal_force, F_c.x(), F_c.y(), F_c.z(), from_ft.x(), from_ft.y(), from_ft.z(),
              plant.arm_ft_distal_mass(), pressed);
  EXPECT_NEAR(from_ft.norm(), F_c.norm(), 0.1 * F_c.norm() + 1.0);
  EXPECT_GT(from_ft.normalized().dot(F_c.normalized()), std::cos(10.0 * M_PI / 180));
  // The reading is the truth plus the arm sensor's bias and noise.
  const FtSensorConfig ft_config = atlas_arm_ft_config();
  for (int k = 0; k < 6; ++k) {
    EXPECT_NEAR(sensors.ft()[k], sensors.ft_truth()[k] + ft_config.bias[k], 6 * ft_config.noise_std[k] + 1e-12);
  }
}

// The default placement (place_beside_atlas_right_arm) is where the
// teapot's spout move meets the forearm: the 2 s minimum-jerk move from the
// hanging arm to the spout pose meets the bottle mid-forearm (inside the
// skin's rings), fires the skin and knocks the bottle over, in towards the
// robot; the arm ends clear of it. (Placed 8 cm further out, the wrist end
// met it, beyond the skin, and only weak tails of the taxels responded.)
TEST(HumanoidSkin, TheSpoutMoveMeetsTheDefaultPlacedBottleAndKnocksItOver) {
  HumanoidParams p;
  p.obstacle = atlas_obstacle("water_bottle_1l");
  HumanoidModel plant(p);
  ForearmSensors sensors(plant);
  StandController ctl(plant);
  const int shx = plant.joint_index("r_arm_shx"), elx = plant.joint_index("r_arm_elx");
  const double y0 = plant.obstacle_pose().translation().y();
  int touching = 0, fired = 0;
  double peak = 0;
  for (int k = 0; k < 3000; ++k) {
    const double u = std::clamp((k * kDt - 0.3) / 2.0, 0.0, 1.0);
    const double s = u * u * u * (10 - 15 * u + 6 * u * u);  // minimum jerk
    ctl.set_target(shx, 1.3 + s * (0.25 - 1.3));
    ctl.set_target(elx, -0.3 + s * (-1.4 + 0.3));
    plant.step(ctl.torque(plant), kDt);
    sensors.sample(kDt);
    if (sensors.contact_truth().mask != 0) {
      ++touching;
      peak = std::max(peak, sensors.contact_truth().normal_force);
      const int j = sensors.skin().nearest_taxel(sensors.contact().point_in_forearm_frame);
      if (sensors.taxels()[j] > sensors.skin().baseline(j) + 60) ++fired;
    }
  }
  const Eigen::Vector3d at = plant.obstacle_pose().translation();
  std::printf("spout move: %d ms in contact, %d with the nearest taxel fired, peak %.0f N, bottle y %.3f -> %.3f\n",
              touching, fired, peak, y0, at.y());
  EXPECT_GT(touching, 20);
  EXPECT_GT(fired, touching / 2);
  EXPECT_EQ(sensors.contact_truth().mask, 0u) << "the spout pose should end clear of the bottle";
  EXPECT_LT(plant.obstacle_pose().linear()(2, 2), 0.5) << "knocked over";
  EXPECT_GT(std::abs(at.y() - y0), 0.1) << "knocked off its place";
  EXPECT_GT(plant.base_position().z(), 0.85) << "the robot kept standing";
}

TEST(HumanoidSkin, WithoutObstacleOnlyFalsePositivesAndSamplingDoesNotAllocate) {
  HumanoidModel plant;  // default: no obstacle
  EXPECT_FALSE(plant.has_obstacle());
  EXPECT_THROW(plant.obstacle_pose(), std::logic_error);
  ForearmSensorsConfig config;
  config.skin.seed = 11;
  ForearmSensors sensors(plant, config);
  EXPECT_EQ(sensors.contact_truth().n_obstacles, 0u);
  StandController ctl(plant);
  const SkinConfig& sc = sensors.skin().config();
  constexpr int kSteps = 400;
  int high = 0;
  std::size_t allocs = 0;
  for (int k = 0; k < kSteps; ++k) {
    plant.step(ctl.torque(plant), kDt);
    {
      test::AllocationGuard guard;
      sensors.sample(kDt);
      allocs += guard.count();
    }
    EXPECT_EQ(sensors.contact_truth().mask, 0u);
    for (int j = 0; j < ForearmSensors::kNumTaxels; ++j) {
      EXPECT_EQ(sensors.skin().pressure(j), 0.0);
      // Above the highest baseline by 10 standard deviations of drift + noise:
      // only a spurious fire gets there.
      if (sensors.taxels()[j] > sc.baseline_max + 10 * (sc.drift_std + sc.noise_std)) ++high;
    }
  }
  EXPECT_EQ(allocs, 0u);
  // Spurious fires: rate · T per taxel, lasting 1–3 updates (mean 2): the
  // expected count of high samples is 384 · 0.02 · 0.4 · 2 ≈ 6; allow 4×.
  const double expected = ForearmSensors::kNumTaxels * sc.spurious_rate * kSteps * kDt * 2;
  std::printf("high samples without contact: %d (expected %.1f)\n", high, expected);
  EXPECT_LE(high, 4 * expected + 4);
}

TEST(HumanoidSkin, DefaultPlantHasNoObstacleBodyAndSensorsDoNotPerturbIt) {
  HumanoidParams with = spout_pose();
  with.obstacle = atlas_obstacle("bin_2l");
  const HumanoidModel plain, spout(spout_pose()), obstacle(with);
  const int bodies = plain.system().getMatterSubsystem().getNumBodies();
  EXPECT_EQ(spout.system().getMatterSubsystem().getNumBodies(), bodies);
  EXPECT_EQ(obstacle.system().getMatterSubsystem().getNumBodies(), bodies + 1);
  EXPECT_EQ(plain.system().getMatterSubsystem().getNumMobilities(),
            obstacle.system().getMatterSubsystem().getNumMobilities() - 6);

  // Two default plants, one read by two sensor sets with the same seeds:
  // the plants stay bitwise equal, the two sensor sets too.
  HumanoidModel a, b;
  ForearmSensors s1(b), s2(b);
  ForearmSensorsConfig other;
  other.skin.seed = 99;
  other.ft.seed = 99;
  ForearmSensors s3(b, other);
  StandController ca(a), cb(b);
  bool skin_differs = false;
  for (int k = 0; k < 50; ++k) {
    a.step(ca.torque(a), kDt);
    b.step(cb.torque(b), kDt);
    s1.sample(kDt);
    s2.sample(kDt);
    s3.sample(kDt);
    ASSERT_EQ(std::memcmp(s1.taxels(), s2.taxels(), ForearmSensors::kNumTaxels), 0) << "step " << k;
    ASSERT_EQ(s1.ft(), s2.ft()) << "step " << k;
    skin_differs |= std::memcmp(s1.taxels(), s3.taxels(), ForearmSensors::kNumTaxels) != 0;
  }
  EXPECT_TRUE(skin_differs);
  EXPECT_NE(s1.ft(), s3.ft());
  EXPECT_EQ(s1.ft_truth(), s3.ft_truth());
  EXPECT_EQ(a.joint_positions(), b.joint_positions());
  EXPECT_EQ(a.encoder_positions(), b.encoder_positions());
  EXPECT_EQ(a.ankle_ft(Foot::kRight), b.ankle_ft(Foot::kRight));
  EXPECT_EQ(a.base_position(), b.base_position());
}

TEST(HumanoidSkin, BadInputsThrowNamingTheField) {
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no throw");
  };
  HumanoidParams p;
  p.obstacle = atlas_obstacle("water_bottle_1l");
  p.obstacle->mass = -1;
  EXPECT_NE(message([&] { HumanoidModel m(p); }).find("mass"), std::string::npos);
  p = HumanoidParams{};
  p.forearm_radius = 0;
  EXPECT_NE(message([&] { HumanoidModel m(p); }).find("forearm_radius"), std::string::npos);
  p = HumanoidParams{};
  p.obstacle = atlas_obstacle("bin_1_3l");
  p.forearm_link = "r_tentacle";
  EXPECT_NE(message([&] { HumanoidModel m(p); }).find("r_tentacle"), std::string::npos);
  EXPECT_NE(message([] { atlas_obstacle("vase"); }).find("vase"), std::string::npos);
  EXPECT_FALSE(atlas_obstacle("none").has_value());
  HumanoidModel m;
  ForearmSensorsConfig c;
  c.ft.noise_std[2] = -1;
  EXPECT_NE(message([&] { ForearmSensors s(m, c); }).find("noise_std[2]"), std::string::npos);
  ForearmSensors s(m);
  EXPECT_NE(message([&] { s.sample(0.0); }).find("dt"), std::string::npos);
}

}  // namespace
}  // namespace skinwbc::sim
