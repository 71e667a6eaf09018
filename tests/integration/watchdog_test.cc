// Killing the optimizer must put the sim into damping within the watchdog
// time, and the damped arm must come to rest: what protects real hardware
// when a controller process dies.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>

#include "components/runtime/clock.h"
#include "tests/integration/harness.h"

using namespace skinwbc;
using runtime::LifecycleState;
using Ms = std::chrono::milliseconds;

namespace {

constexpr double kWaitTimeout = 0.1;  // s: lockstep_wait_timeout given to the sim
constexpr double kStatusPeriod = 0.02;

TEST(Watchdog, KilledOptimizerPutsSimIntoDampingAndArmComesToRest) {
  test::TempDir dir;
  const auto graph = dir.write(
      "arm.xml", test::arm_graph_xml(0.0, "<param name=\"lockstep_wait_timeout\" value=\"0.1\"/>"));
  test::GraphFixture fx(graph, 33);
  runtime::Reader<msg::JointState> states(fx.participant(), "joint_state", runtime::qos::kControl);
  fx.runner().wait_active(std::chrono::seconds(60));

  // Let the loop run for 1 s of sim time, then kill the optimizer mid-motion.
  std::string why;
  ASSERT_TRUE(fx.runner().wait_until(
      [](const launcher::StatusMap& st) {
        auto it = st.find("sim");
        return it != st.end() && it->second.sim_time() > 1.5;
      },
      std::chrono::seconds(60), &why))
      << why;
  ASSERT_EQ(fx.runner().status("sim")->flags() & runtime::status_flags::kDamping, 0u);
  const auto t_kill = std::chrono::steady_clock::now();
  std::printf("killing wbo at monotonic %.6f s\n", static_cast<double>(runtime::monotonic_ns()) * 1e-9);
  fx.runner().processes().signal("wbo", SIGKILL);

  ASSERT_TRUE(fx.runner().wait_until(
      [](const launcher::StatusMap& st) {
        auto it = st.find("sim");
        return it != st.end() && (it->second.flags() & runtime::status_flags::kDamping) != 0;
      },
      std::chrono::seconds(10), &why))
      << why;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_kill).count();
  // The watchdog time, plus one status period to hear about it, plus the
  // reaction of the DDS status path on a loaded 2-core machine.
  std::printf("damping reported %.3f s after the kill (watchdog %.3f s)\n", elapsed, kWaitTimeout);
  EXPECT_LT(elapsed, kWaitTimeout + kStatusPeriod + 0.25);
  EXPECT_GE(elapsed, kWaitTimeout * 0.9);  // it did wait for the command first

  // Damped, the arm sags under gravity and comes to rest (overdamped, the
  // slowest mode decays with ~2.5 s): after 5 s of sim time in damping every
  // joint velocity is below 0.05 rad/s — about 0.01 rad/s of motion left
  // plus the sim's velocity noise (5e-3 rad/s std) — and the states say
  // "damping".
  msg::JointState st{}, first{};
  bool have_first = false;
  runtime::dds::GuardCondition never;
  runtime::InputWait wait(never);
  wait.attach(states);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  bool settled = false;
  while (!settled && std::chrono::steady_clock::now() < deadline) {
    wait.wait(Ms(50));
    while (states.take(st)) {
      if ((st.flags() & 1u) == 0) continue;  // not yet damping
      if (!have_first) {
        first = st;
        have_first = true;
      }
      if (st.sim_time() > first.sim_time() + 5.0) {
        settled = true;
        break;
      }
    }
  }
  ASSERT_TRUE(settled) << "no damped state 5 s after the trip";
  for (int j = 0; j < 4; ++j) {
    EXPECT_TRUE(std::isfinite(st.position()[j]));
    EXPECT_LT(std::abs(st.velocity()[j]), 0.05) << "joint " << j;
  }
  fx.runner().poll();
  EXPECT_FALSE(fx.runner().processes().alive("wbo"));  // the one we killed
  EXPECT_TRUE(fx.runner().unexpected_exits().empty());  // and nothing else died
  EXPECT_TRUE(fx.runner().processes().alive("sim"));
}

}  // namespace
