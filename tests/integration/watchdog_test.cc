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
  const std::int64_t t_kill = runtime::monotonic_ns();
  fx.runner().processes().signal("wbo", SIGKILL);

  // The sim stamps the moment its flags changed (flags_changed_ns). What
  // reaches an observer can be delayed further by Fast DDS in the
  // observer's own process, which also talked to the dead peer (seen once:
  // ~0.9 s), so the timing is taken from that stamp, not from arrival.
  std::string why2;
  ASSERT_TRUE(fx.runner().wait_until(
      [](const launcher::StatusMap& m) {
        auto it = m.find("sim");
        return it != m.end() && (it->second.flags() & runtime::status_flags::kDamping) != 0;
      },
      std::chrono::seconds(10), &why2))
      << why2;
  const double elapsed =
      static_cast<double>(fx.runner().status("sim")->flags_changed_ns() - t_kill) * 1e-9;
  std::printf("sim entered damping %.3f s after the kill (watchdog %.3f s)\n", elapsed,
              kWaitTimeout);
  // The watchdog time plus the sim's own scheduling on a loaded machine.
  EXPECT_LT(elapsed, kWaitTimeout + 0.05);
  EXPECT_GE(elapsed, kWaitTimeout * 0.9);  // it did wait for the command first

  msg::JointState st{};
  runtime::dds::GuardCondition never;
  runtime::InputWait wait(never);
  wait.attach(states);
  double first_damped_time = -1.0;

  // Damped, the arm sags under gravity and comes to rest (overdamped, the
  // slowest mode decays with ~2.5 s): after 5 s of sim time in damping every
  // joint velocity is below 0.05 rad/s — about 0.01 rad/s of motion left
  // plus the sim's velocity noise (5e-3 rad/s std) — and the states say
  // "damping".
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  bool settled = false;
  while (!settled && std::chrono::steady_clock::now() < deadline) {
    wait.wait(Ms(50));
    while (states.take(st)) {
      if ((st.flags() & 1u) == 0) continue;  // not yet damping
      if (first_damped_time < 0) first_damped_time = st.sim_time();
      if (st.sim_time() > first_damped_time + 5.0) {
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
