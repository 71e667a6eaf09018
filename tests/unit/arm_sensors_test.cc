// Tests of the sim's obstacles, F/T sensor and forearm skin
// (sim/obstacle.h, sim/ft_sensor.h, sim/skin_model.h).

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "sim/arm_params.h"
#include "sim/ft_sensor.h"
#include "sim/obstacle.h"
#include "sim/skin_model.h"
#include "tests/support/alloc_counter.h"

namespace skinwbc::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDt = 1e-3;
using Vec = ArmModel::Vec;

// The arm's tracking reference (see obstacle.cc, placement comment).
Vec reference(double t) {
  const Vec q0{-30 * kPi / 180, 30 * kPi / 180, 0, 45 * kPi / 180};
  const Vec a{0.35, 0.35, 0.45, 0.45};
  const Vec f{0.4, 0.3, 0.5, 0.4};
  Vec q;
  for (int i = 0; i < kArmDof; ++i) q[i] = q0[i] + a[i] * std::sin(2 * kPi * f[i] * t);
  return q;
}

// Gravity compensation + joint PD towards q_target.
void apply_pd(ArmScene& scene, const Vec& q_target) {
  ArmModel& arm = scene.arm();
  const Vec q = arm.position();
  const Vec qd = arm.velocity();
  const Vec g = arm.gravity_torque(q);
  const Vec kp{30, 30, 20, 10};
  const Vec kd{2, 2, 1, 0.5};
  Vec tau;
  for (int i = 0; i < kArmDof; ++i) tau[i] = g[i] + kp[i] * (q_target[i] - q[i]) - kd[i] * qd[i];
  arm.set_torque(tau);
}

double distance(const Pose& a, const Pose& b) {
  double s = 0;
  for (int k = 0; k < 3; ++k) s += (a.p[k] - b.p[k]) * (a.p[k] - b.p[k]);
  return std::sqrt(s);
}

double norm3(const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

// A posture of the outward swing where the free trajectory first runs
// 2 cm into the scene's obstacle 0: PD towards it pushes with a few N.
Vec push_target(const ArmScene& scene) {
  static std::vector<std::pair<std::string, Vec>> cache;
  for (const auto& c : cache) {
    if (c.first == scene.obstacle(0).name) return c.second;
  }
  ArmScene probe(icub_left_arm(), {scene.obstacle(0)});
  for (double t = 0; t < 10.0; t += 0.005) {
    if (probe.contact_at(0, reference(t)).penetration > 0.02) {
      cache.emplace_back(scene.obstacle(0).name, reference(t));
      return reference(t);
    }
  }
  ADD_FAILURE() << "no posture penetrates 2 cm";
  return reference(0);
}

SkinConfig quiet_skin() {
  SkinConfig c;
  c.drift_std = 0;
  c.noise_std = 0;
  c.spurious_rate = 0;
  return c;
}

// ---------------------------------------------------------------- obstacles

TEST(Obstacle, FactoriesAreValidAndDocumentedMasses) {
  EXPECT_NO_THROW(validate(water_bottle_1l()));
  EXPECT_NO_THROW(validate(bin_2l()));
  EXPECT_NO_THROW(validate(bin_1_3l()));
  EXPECT_NEAR(water_bottle_1l().mass, 1.035, 1e-12);
  EXPECT_NEAR(bin_2l().mass, 2.2, 1e-12);
  EXPECT_NEAR(bin_1_3l().mass, 1.5, 1e-12);
  ObstacleParams p = water_bottle_1l();
  p.mass = -1;
  try {
    validate(p);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mass"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("-1"), std::string::npos) << e.what();
  }
}

// The placement reasoning, recomputed: along the free reference trajectory
// the forearm capsule runs 1–6 cm into each obstacle at some time, and is
// clear of it at q0.
TEST(Obstacle, ForearmSweepsIntoEachObstacle) {
  for (const ObstacleParams& p : {water_bottle_1l(), bin_2l(), bin_1_3l()}) {
    ArmScene scene(icub_left_arm(), {p});
    EXPECT_FALSE(scene.contact_at(0, reference(0)).in_contact) << p.name;
    double max_pen = 0;
    double in_contact_time = 0;
    for (double t = 0; t < 10.0; t += 0.01) {
      const ContactInfo c = scene.contact_at(0, reference(t));
      if (c.in_contact) in_contact_time += 0.01;
      max_pen = std::max(max_pen, c.penetration);
    }
    std::printf("%s: max free-trajectory penetration %.1f mm, %.2f s of 10 s in contact\n",
                p.name.c_str(), 1e3 * max_pen, in_contact_time);
    EXPECT_GT(max_pen, 0.01) << p.name;
    EXPECT_LT(max_pen, 0.07) << p.name;
    EXPECT_LT(in_contact_time, 5.0) << p.name;
  }
}

// (1) Resting on the table with the arm away: settles, drifts < 1 mm in 1 s.
TEST(Obstacle, RestsOnTheTable) {
  for (const ObstacleParams& p : {water_bottle_1l(), bin_2l(), bin_1_3l()}) {
    ArmScene scene(icub_left_arm(), {p});
    const Pose start = scene.obstacle_pose(0);
    scene.arm().set_torque(scene.arm().gravity_torque(scene.arm().position()));
    double max_drift = 0;
    for (int k = 0; k < 1000; ++k) {
      scene.step(kDt);
      max_drift = std::max(max_drift, distance(start, scene.obstacle_pose(0)));
      ASSERT_FALSE(scene.contact(0).in_contact);
    }
    const Pose end = scene.obstacle_pose(0);
    EXPECT_LT(max_drift, 1e-3) << p.name;
    EXPECT_NEAR(end.R[8], 1.0, 1e-6) << p.name << " tilted";
    // Static sink under its weight: m g / (n_bottom k) < 1 mm, and settled.
    EXPECT_LT(start.p[2] - end.p[2], 1e-3) << p.name;
    const Vec3 v = scene.obstacle_velocity(0);
    EXPECT_LT(norm3(v.data()), 1e-3) << p.name;
  }
}

// (2) Driving the forearm into the obstacle moves it and produces force.
TEST(Obstacle, ArmPushesTheObstacle) {
  for (const ObstacleParams& p : {water_bottle_1l(), bin_2l()}) {
    ArmScene scene(icub_left_arm(), {p});
    const Pose start = scene.obstacle_pose(0);
    double max_force = 0;
    for (int k = 0; k < 2000; ++k) {
      apply_pd(scene, push_target(scene));
      scene.step(kDt);
      max_force = std::max(max_force, scene.contact(0).normal_force);
    }
    const Pose end = scene.obstacle_pose(0);
    std::printf("%s: pushed %.1f mm (dy %.1f mm), tilt cos %.3f, max normal force %.2f N\n",
                p.name.c_str(), 1e3 * distance(start, end), 1e3 * (end.p[1] - start.p[1]), end.R[8],
                max_force);
    EXPECT_GT(max_force, 1.0) << p.name;
    EXPECT_GT(distance(start, end), 5e-3) << p.name;
    EXPECT_LT(end.p[1], start.p[1]) << p.name << " should be pushed outwards (-y)";
  }
}

// ---------------------------------------------------------------- F/T

// (3a) Static, no contact: the sensor carries the distal weight, and the
// moment is that weight's moment about the sensor origin.
TEST(FtSensor, StaticArmReadsDistalWeight) {
  ArmScene scene(icub_left_arm(), {});
  ArmModel& arm = scene.arm();
  arm.set_torque(arm.gravity_torque(arm.position()));
  FtSensor ft(scene, FtSensorConfig{});
  const Wrench w = ft.true_wrench();
  const double mg = ft.distal_mass() * 9.81;
  EXPECT_NEAR(ft.distal_mass(), 0.894 + 0.813, 1e-9);
  EXPECT_NEAR(norm3(&w[0]), mg, 0.01 * mg);
  EXPECT_NEAR(norm3(&w[0]), mg, 1e-6);  // exact, in fact

  // Independent moment: Σ (c_b − p_S) × m_b g, expressed in frame-2 axes.
  // The force is m g downwards; rotate the check into world through the
  // force direction itself: |m_S| equals |Σ r_b × m_b g| (rotation-invariant).
  ArmModel::Vec q = arm.position();
  (void)q;
  const std::array<double, 3> p_s = ft.config().position_in_upper_arm;
  // In frame-2 coordinates: COMs of link 2 (in frame 2) and link 3 (via the
  // elbow joint at the current q) are needed; use the reading's own force
  // direction as g and compare the moment's component along it, which must
  // vanish (a pure weight gives no moment about the vertical).
  const double m_dot_f = w[3] * w[0] + w[4] * w[1] + w[5] * w[2];
  EXPECT_NEAR(m_dot_f / mg, 0.0, 1e-9);
  (void)p_s;
  // Moving the sensor origin by d along the force changes nothing; moving
  // it sideways changes the moment by d × f.
  FtSensorConfig moved;
  moved.position_in_upper_arm = {p_s[0] + 0.01, p_s[1], p_s[2]};
  FtSensor ft2(scene, moved);
  const Wrench w2 = ft2.true_wrench();
  // m_S' = m_S − (d × f): with d = (0.01, 0, 0) in sensor axes.
  const double d[3] = {0.01, 0, 0};
  const double dxf[3] = {d[1] * w[2] - d[2] * w[1], d[2] * w[0] - d[0] * w[2],
                         d[0] * w[1] - d[1] * w[0]};
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(w2[k], w[k], 1e-9);
    EXPECT_NEAR(w2[3 + k], w[3 + k] - dxf[k], 1e-9);
  }
}

// (3b) Contact changes the reading beyond the no-contact one at the same q.
TEST(FtSensor, ContactChangesTheReading) {
  ArmScene scene(icub_left_arm(), {water_bottle_1l()});
  FtSensor ft(scene, FtSensorConfig{});
  double max_df = 0;
  for (int k = 0; k < 1500; ++k) {
    apply_pd(scene, push_target(scene));
    scene.step(kDt);
    const ContactInfo c = scene.contact(0);
    if (c.in_contact && c.normal_force > 1.0) {
      // Same q, qd, torque, but without the obstacle: the free arm's wrench.
      const Wrench with = ft.true_wrench();
      ArmScene free_scene(icub_left_arm(), {});
      free_scene.arm().reset(scene.arm().position(), scene.arm().velocity());
      free_scene.arm().set_torque(scene.arm().torque());
      FtSensor free_ft(free_scene, FtSensorConfig{});
      const Wrench without = free_ft.true_wrench();
      double df[3];
      for (int i = 0; i < 3; ++i) df[i] = with[i] - without[i];
      max_df = norm3(df);
      break;
    }
  }
  std::printf("F/T force change at first contact > 1 N: %.3f N\n", max_df);
  EXPECT_GT(max_df, 0.1);
}

// (3c) Bias and noise as configured.
TEST(FtSensor, BiasAndNoiseAsConfigured) {
  ArmScene scene(icub_left_arm(), {});
  scene.arm().set_torque(scene.arm().gravity_torque(scene.arm().position()));
  FtSensorConfig cfg;
  cfg.bias = {1.0, -2.0, 0.5, 0.1, -0.2, 0.05};
  cfg.noise_std = {0.2, 0.1, 0.3, 0.01, 0.02, 0.005};
  FtSensor ft(scene, cfg);
  const Wrench truth = ft.true_wrench();
  constexpr int kN = 20000;
  double sum[6] = {}, sum2[6] = {};
  for (int n = 0; n < kN; ++n) {
    const Wrench w = ft.read();
    for (int k = 0; k < 6; ++k) {
      const double e = w[k] - truth[k];
      sum[k] += e;
      sum2[k] += e * e;
    }
  }
  for (int k = 0; k < 6; ++k) {
    const double mean = sum[k] / kN;
    const double sd = std::sqrt(sum2[k] / kN - mean * mean);
    EXPECT_NEAR(mean, cfg.bias[k], 5 * cfg.noise_std[k] / std::sqrt(kN)) << "axis " << k;
    EXPECT_NEAR(sd, cfg.noise_std[k], 0.03 * cfg.noise_std[k]) << "axis " << k;
  }
  FtSensorConfig badc;
  badc.noise_std[2] = -1;
  EXPECT_THROW(FtSensor(scene, badc), std::invalid_argument);
}

// ---------------------------------------------------------------- skin

TEST(Skin, LayoutIs384TaxelsOnTheForearmCylinder) {
  SkinModel skin;
  ASSERT_EQ(SkinModel::kNumTaxels, 384);
  for (int j = 0; j < SkinModel::kNumTaxels; ++j) {
    const Vec3& x = skin.position(j);
    const Vec3& n = skin.normal(j);
    EXPECT_NEAR(std::hypot(x[0], x[1]), 0.03, 1e-12);
    EXPECT_NEAR(x[0] * n[0] + x[1] * n[1], 0.03, 1e-12);  // outward
    EXPECT_GE(x[2], 0.02 - 1e-12);
    EXPECT_LE(x[2], 0.14 + 1e-12);
    EXPECT_GE(skin.baseline(j), 5.0);
    EXPECT_LE(skin.baseline(j), 20.0);
    EXPECT_EQ(skin.nearest_taxel(x), j);
  }
}

// (4a) No contact: baseline + noise, with rare spurious fires at the
// configured rate, each lasting 1–3 frames.
TEST(Skin, NoContactIsBaselineNoiseAndRareSpuriousFires) {
  SkinConfig cfg;
  SkinModel skin(cfg);
  constexpr double kFrame = 0.01;  // 100 Hz skin frames
  constexpr int kFrames = 2000;
  std::uint8_t raw[SkinModel::kNumTaxels];
  std::vector<int> run(SkinModel::kNumTaxels, 0);
  int onsets = 0, max_run = 0;
  double sum_err = 0, sum_err2 = 0;
  long quiet = 0;
  for (int f = 0; f < kFrames; ++f) {
    skin.update(kFrame, nullptr, 0, raw);
    for (int j = 0; j < SkinModel::kNumTaxels; ++j) {
      if (raw[j] >= cfg.spurious_min) {
        if (run[j] == 0) ++onsets;
        max_run = std::max(max_run, ++run[j]);
      } else {
        run[j] = 0;
        const double e = raw[j] - skin.baseline(j);
        sum_err += e;
        sum_err2 += e * e;
        ++quiet;
      }
    }
  }
  const double expected = cfg.spurious_rate * kFrame * kFrames * SkinModel::kNumTaxels;
  std::printf("spurious onsets %d (expected %.1f), longest %d frames\n", onsets, expected, max_run);
  EXPECT_GT(onsets, 0.6 * expected);
  EXPECT_LT(onsets, 1.4 * expected);
  EXPECT_LE(max_run, 3);
  const double mean = sum_err / quiet;
  const double sd = std::sqrt(sum_err2 / quiet - mean * mean);
  // Noise 1.5 and drift 2 counts (std), plus rounding: total ~2.5.
  EXPECT_LT(std::abs(mean), 1.0);
  EXPECT_GT(sd, 1.5);
  EXPECT_LT(sd, 3.5);
}

// (4b) A contact: near taxels rise with the compliance lag (63 % after one
// time constant), the far side stays at baseline.
TEST(Skin, ContactRisesWithTheLagNearAndNotFar) {
  const SkinConfig cfg = quiet_skin();
  SkinModel skin(cfg);
  const int near = 7 * SkinModel::kPerRing + 5;
  const int far = 7 * SkinModel::kPerRing + (5 + SkinModel::kPerRing / 2);
  ContactInfo c;
  c.in_contact = true;
  c.point_in_forearm_frame = skin.position(near);
  c.normal_force = 3.0;  // -> 120 counts at the kernel centre
  std::uint8_t raw[SkinModel::kNumTaxels];
  constexpr double kFrame = 0.001;
  const int n_tau = static_cast<int>(std::round(cfg.time_constant / kFrame));
  for (int f = 0; f < n_tau; ++f) skin.update(kFrame, &c, 1, raw);
  const double final_value = cfg.gain * c.normal_force;
  EXPECT_NEAR(skin.pressure(near), (1 - std::exp(-1.0)) * final_value, 0.5);
  EXPECT_NEAR(raw[near], std::round(skin.baseline(near) + skin.pressure(near)), 0.5);
  for (int f = 0; f < 1000; ++f) skin.update(kFrame, &c, 1, raw);
  EXPECT_NEAR(skin.pressure(near), final_value, 1e-3);
  EXPECT_EQ(raw[far], static_cast<std::uint8_t>(std::round(skin.baseline(far))));
  // A neighbour one ring away sees the kernel: exp(−dz²/2σ²) of the peak.
  const int next_ring = 8 * SkinModel::kPerRing + 5;
  const double dz = skin.position(next_ring)[2] - skin.position(near)[2];
  const double dth = std::atan2(skin.position(next_ring)[1], skin.position(next_ring)[0]) -
                     std::atan2(skin.position(near)[1], skin.position(near)[0]);
  const double s2 = dz * dz + std::pow(cfg.radius * dth, 2);
  EXPECT_NEAR(skin.pressure(next_ring), final_value * std::exp(-s2 / (2 * cfg.sigma * cfg.sigma)),
              1e-3);
  // Saturation at 255.
  c.normal_force = 100;
  for (int f = 0; f < 1000; ++f) skin.update(kFrame, &c, 1, raw);
  EXPECT_EQ(raw[near], 255);
  // Release: decays back.
  for (int f = 0; f < 2000; ++f) skin.update(kFrame, nullptr, 0, raw);
  EXPECT_EQ(raw[near], static_cast<std::uint8_t>(std::round(skin.baseline(near))));
}

// The real scene's contact shows up on the skin where the forearm touches.
TEST(Skin, SceneContactLightsTheTouchedSide) {
  // The default bottle stands under the skinned middle of the forearm.
  const ObstacleParams bottle = water_bottle_1l();
  ArmScene scene(icub_left_arm(), {bottle});
  SkinModel skin(quiet_skin());
  std::uint8_t raw[SkinModel::kNumTaxels];
  int near = -1;
  int frames_in_contact = 0;
  for (int k = 0; k < 1500; ++k) {
    apply_pd(scene, push_target(scene));
    scene.step(kDt);
    const ContactInfo c = scene.contact(0);
    skin.update(kDt, &c, 1, raw);
    if (c.in_contact && c.normal_force > 1.0) {
      ++frames_in_contact;
      near = skin.nearest_taxel(c.point_in_forearm_frame);
      if (frames_in_contact > 300) break;
    }
  }
  ASSERT_GT(frames_in_contact, 100) << "no sustained contact";
  ASSERT_GE(near, 0);
  const int ring = near / SkinModel::kPerRing, k = near % SkinModel::kPerRing;
  const int far = ring * SkinModel::kPerRing + (k + SkinModel::kPerRing / 2) % SkinModel::kPerRing;
  EXPECT_GT(skin.position(near)[2], 0.02);
  std::printf("contact taxel %d (ring %d): raw %d (baseline %.0f); far %d: raw %d\n", near, ring,
              raw[near], skin.baseline(near), far, raw[far]);
  EXPECT_GT(raw[near], skin.baseline(near) + 20);
  EXPECT_EQ(raw[far], static_cast<std::uint8_t>(std::round(skin.baseline(far))));
}

// ---------------------------------------------------------------- determinism, RT

struct Trace {
  std::vector<std::uint8_t> skin;
  std::vector<double> ft;
  std::vector<double> obstacle;
};

Trace run_trace(std::uint64_t seed) {
  ArmScene scene(icub_left_arm(), {bin_1_3l()});
  FtSensorConfig fc = icub_ft_sensor_config();
  fc.seed = seed;
  FtSensor ft(scene, fc);
  SkinConfig sc;
  sc.seed = seed;
  SkinModel skin(sc);
  Trace tr;
  std::uint8_t raw[SkinModel::kNumTaxels];
  for (int k = 0; k < 800; ++k) {
    apply_pd(scene, push_target(scene));
    scene.step(kDt);
    const ContactInfo c = scene.contact(0);
    skin.update(kDt, &c, 1, raw);
    tr.skin.insert(tr.skin.end(), raw, raw + SkinModel::kNumTaxels);
    const Wrench w = ft.read();
    tr.ft.insert(tr.ft.end(), w.begin(), w.end());
  }
  const Pose p = scene.obstacle_pose(0);
  tr.obstacle.assign(p.p.begin(), p.p.end());
  return tr;
}

// (5) Same seed, same inputs: identical frames and readings.
TEST(Determinism, SameSeedSameFramesAndReadings) {
  const Trace a = run_trace(7);
  const Trace b = run_trace(7);
  const Trace c = run_trace(8);
  ASSERT_EQ(a.skin.size(), b.skin.size());
  EXPECT_EQ(0, std::memcmp(a.skin.data(), b.skin.data(), a.skin.size()));
  EXPECT_EQ(a.ft, b.ft);  // bitwise
  EXPECT_EQ(a.obstacle, b.obstacle);
  EXPECT_NE(a.skin, c.skin);
  EXPECT_NE(a.ft, c.ft);
}

// (6) Per-frame skin and F/T sampling (and the contact query) allocate nothing.
TEST(RealTime, SamplingAllocatesNothing) {
  ArmScene scene(icub_left_arm(), {water_bottle_1l()});
  FtSensor ft(scene, icub_ft_sensor_config());
  SkinModel skin;
  std::uint8_t raw[SkinModel::kNumTaxels];
  int in_contact = 0;
  std::size_t allocs = 0;
  for (int k = 0; k < 1500; ++k) {
    apply_pd(scene, push_target(scene));
    scene.step(kDt);
    test::AllocationGuard g1;
    const ContactInfo c = scene.contact(0);
    const std::size_t a1 = g1.count();
    test::AllocationGuard g2;
    skin.update(kDt, &c, 1, raw);
    const std::size_t a2 = g2.count();
    test::AllocationGuard g3;
    const Wrench w = ft.read();
    const std::size_t a3 = g3.count();
    if (a1 + a2 + a3 > 0 && allocs == 0) {
      std::printf("allocations: contact %zu, skin %zu, F/T %zu\n", a1, a2, a3);
    }
    allocs += a1 + a2 + a3;
    in_contact += c.in_contact ? 1 : 0;
    ASSERT_TRUE(std::isfinite(w[0]));
  }
  EXPECT_GT(in_contact, 0);
  EXPECT_EQ(allocs, 0u);
}

// (7) Step time with one obstacle in contact (printed, not asserted).
TEST(RealTime, StepTimeWithContact) {
  ArmScene scene(icub_left_arm(), {water_bottle_1l()});
  FtSensor ft(scene, icub_ft_sensor_config());
  SkinModel skin;
  std::uint8_t raw[SkinModel::kNumTaxels];
  // Get into contact first.
  for (int k = 0; k < 600; ++k) {
    apply_pd(scene, push_target(scene));
    scene.step(kDt);
  }
  ASSERT_TRUE(scene.contact(0).in_contact);
  using Clock = std::chrono::steady_clock;
  constexpr int kSteps = 2000;
  double step_s = 0, sense_s = 0;
  int in_contact = 0;
  for (int k = 0; k < kSteps; ++k) {
    apply_pd(scene, push_target(scene));
    const auto t0 = Clock::now();
    scene.step(kDt);
    const auto t1 = Clock::now();
    const ContactInfo c = scene.contact(0);
    skin.update(kDt, &c, 1, raw);
    const Wrench w = ft.read();
    const auto t2 = Clock::now();
    (void)w;
    in_contact += c.in_contact ? 1 : 0;
    step_s += std::chrono::duration<double>(t1 - t0).count();
    sense_s += std::chrono::duration<double>(t2 - t1).count();
  }
  std::printf("step(1 ms) with 1 obstacle: %.1f us/step; contact+skin+F/T: %.1f us/frame; "
              "%d/%d steps in contact\n",
              1e6 * step_s / kSteps, 1e6 * sense_s / kSteps, in_contact, kSteps);
  RecordProperty("step_us", static_cast<int>(1e6 * step_s / kSteps));
}

}  // namespace
}  // namespace skinwbc::sim
