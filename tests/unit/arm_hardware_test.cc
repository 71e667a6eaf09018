#include "sim/arm_hardware.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace skinwbc::sim;

namespace {

HardwareConfig quiet() {
  HardwareConfig c;
  c.encoder_noise = c.velocity_noise = c.torque_noise = 0.0;
  return c;
}

std::array<double, 4> hold(const ArmHardware& hw) {
  return hw.model().gravity_torque(hw.model().position());
}

TEST(ArmHardware, NaNAndInfCommandsAreRejectedCountedAndNeverApplied) {
  ArmHardware hw(icub_left_arm(), quiet());
  auto g = hold(hw);
  ASSERT_EQ(hw.submit(g.data(), 4), CommandVerdict::kAccepted);
  hw.step();
  double bad[4] = {g[0], std::numeric_limits<double>::quiet_NaN(), g[2], g[3]};
  EXPECT_EQ(hw.submit(bad, 4), CommandVerdict::kRejectedNonFinite);
  bad[1] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(hw.submit(bad, 4), CommandVerdict::kRejectedNonFinite);
  EXPECT_EQ(hw.submit(g.data(), 3), CommandVerdict::kRejectedSize);
  EXPECT_EQ(hw.rejected(), 3u);
  hw.step();
  for (int j = 0; j < 4; ++j) {
    EXPECT_EQ(hw.applied_torque()[j], g[j]) << "the last valid command is held";
    EXPECT_TRUE(std::isfinite(hw.model().position()[j]));
  }
}

TEST(ArmHardware, ClampsToTorqueLimits) {
  const auto params = icub_left_arm();
  ArmHardware hw(params, quiet());
  const double big[4] = {1e6, -1e6, 0.0, 0.0};
  EXPECT_EQ(hw.submit(big, 4), CommandVerdict::kClamped);
  hw.step();
  EXPECT_EQ(hw.applied_torque()[0], params.joints[0].tau_max);
  EXPECT_EQ(hw.applied_torque()[1], -params.joints[1].tau_max);
  EXPECT_EQ(hw.clamped(), 1u);
}

TEST(ArmHardware, WatchdogTripsAfterTimeoutWithoutValidCommandAndDamps) {
  HardwareConfig c = quiet();
  c.watchdog_timeout = 0.02;
  ArmHardware hw(icub_left_arm(), c);
  const double zero[4] = {0, 0, 0, 0};
  ASSERT_EQ(hw.submit(zero, 4), CommandVerdict::kAccepted);  // arm falls freely
  const double nan[4] = {std::nan(""), 0, 0, 0};
  int steps_until_trip = 0;
  while (!hw.damping() && steps_until_trip < 1000) {
    hw.submit(nan, 4);  // a stream of invalid commands does not feed the watchdog
    hw.step();
    ++steps_until_trip;
  }
  // Trips on the first step after 20 ms without a valid command.
  EXPECT_EQ(steps_until_trip, 21);
  // Damping opposes the motion.
  const auto qd = hw.model().velocity();
  for (int j = 0; j < 4; ++j) {
    if (std::abs(qd[j]) > 1e-6) {
      EXPECT_LT(hw.applied_torque()[j] * qd[j], 0.0) << "joint " << j;
    }
  }
  // A valid command ends damping.
  EXPECT_EQ(hw.submit(zero, 4), CommandVerdict::kAccepted);
  EXPECT_FALSE(hw.damping());
}

double max_speed(const ArmHardware& hw) {
  double m = 0;
  for (double v : hw.model().velocity()) m = std::max(m, std::abs(v));
  return m;
}

TEST(ArmHardware, DampedArmComesToRest) {
  // Damping alone lets the arm sag under gravity (overdamped, time constant
  // ~2.5 s for the elbow) until it rests against its limits: the speed
  // decays and stays small.
  ArmHardware hw(icub_left_arm(), quiet());
  hw.trip_watchdog();
  for (int i = 0; i < 2000; ++i) hw.step();
  const double at_2s = max_speed(hw);
  for (int i = 0; i < 6000; ++i) hw.step();
  const double at_8s = max_speed(hw);
  EXPECT_LT(at_8s, 0.01);
  EXPECT_LT(at_8s, at_2s / 3.0);
  EXPECT_TRUE(hw.damping());
}

TEST(ArmHardware, NoiseIsSeededAndDeterministic) {
  HardwareConfig c;  // default noise
  ArmHardware a(icub_left_arm(), c), b(icub_left_arm(), c);
  c.seed = 2;
  ArmHardware other(icub_left_arm(), c);
  SensorReading ra, rb, ro;
  a.read(ra);
  b.read(rb);
  other.read(ro);
  EXPECT_EQ(ra.q, rb.q);
  EXPECT_EQ(ra.tau, rb.tau);
  EXPECT_NE(ra.q, ro.q);
  // And it is noise of the configured size around the true posture.
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(ra.q[j], a.model().position()[j], 5 * c.encoder_noise);
}

TEST(ArmHardware, RejectsBadConfig) {
  HardwareConfig c;
  c.dt = 0;
  EXPECT_THROW(ArmHardware(icub_left_arm(), c), std::invalid_argument);
  c = HardwareConfig{};
  c.watchdog_timeout = -1;
  EXPECT_THROW(ArmHardware(icub_left_arm(), c), std::invalid_argument);
}

}  // namespace
