// Real-time mode on the wall clock: the loop runs, missed cycles are
// counted, and when the optimizer dies the watchdog damps the arm exactly
// watchdog_timeout of sim time after the last valid command — whatever the
// machine's load does to the wall clock.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>

#include "tests/integration/harness.h"

using namespace skinwbc;
using Ms = std::chrono::milliseconds;

namespace {

constexpr double kDt = 0.001;
constexpr double kWatchdog = 0.05;

TEST(RealTime, WatchdogDampsWatchdogTimeoutAfterTheLastCommand) {
  test::TempDir dir;
  std::string xml = test::arm_graph_xml(
      0.0, "<param name=\"watchdog_timeout\" value=\"0.05\"/>", "<param name=\"sync\" value=\"latest\"/>");
  const auto pos = xml.find("value=\"lockstep\"");
  ASSERT_NE(pos, std::string::npos);
  xml.replace(pos, std::string("value=\"lockstep\"").size(), "value=\"realtime\"");
  test::GraphFixture fx(dir.write("rt.xml", xml), 37);
  runtime::Reader<msg::JointState> states(fx.participant(), "joint_state", runtime::qos::kControl);
  runtime::Reader<msg::TorqueCommand> commands(fx.participant(), "torque_command",
                                               runtime::qos::kControl);
  fx.runner().wait_active(std::chrono::seconds(60));

  // Running on the wall clock: sim time advances (ticks skipped under load
  // do not advance it, so allow it to lag).
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  ASSERT_TRUE(fx.runner().wait_until(
      [](const launcher::StatusMap& st) {
        auto it = st.find("sim");
        return it != st.end() && it->second.sim_time() > 1.0;
      },
      std::chrono::seconds(30), &why))
      << why;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GT(wall, 0.9) << "1 s of sim time in real-time mode cannot take less than ~1 s";
  fx.runner().poll();
  const std::uint64_t missed_before = fx.runner().status("sim")->missed_cycles();
  ASSERT_EQ(fx.runner().status("sim")->flags() & runtime::status_flags::kDamping, 0u);

  fx.runner().processes().signal("wbo", SIGKILL);

  // Follow both streams until the first damped state.
  runtime::dds::GuardCondition never;
  runtime::InputWait wait(never);
  wait.attach(states);
  wait.attach(commands);
  msg::JointState st{};
  msg::TorqueCommand cmd{};
  std::uint64_t last_cmd_cycle = 0;
  bool damped = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!damped && std::chrono::steady_clock::now() < deadline) {
    wait.wait(Ms(20));
    while (commands.take(cmd)) last_cmd_cycle = std::max(last_cmd_cycle, cmd.cycle());
    while (states.take(st)) {
      if ((st.flags() & 1u) != 0) {
        damped = true;
        break;
      }
    }
  }
  while (commands.take(cmd)) last_cmd_cycle = std::max(last_cmd_cycle, cmd.cycle());
  ASSERT_TRUE(damped) << "the sim never reported damping";
  // The last command answered state `last_cmd_cycle` and was applied at the
  // tick after it; the watchdog trips on the first step with more than
  // watchdog_timeout of sim time since then.
  const double since = st.sim_time() - static_cast<double>(last_cmd_cycle) * kDt;
  std::printf("first damped state %.3f s of sim time after the last command's cycle\n", since);
  EXPECT_GE(since, kWatchdog);
  EXPECT_LE(since, kWatchdog + 5 * kDt);

  // Every tick without a command is a counted missed cycle.
  ASSERT_TRUE(fx.runner().wait_until(
      [&](const launcher::StatusMap& s) {
        auto it = s.find("sim");
        return it != s.end() && it->second.missed_cycles() >=
                                    missed_before + static_cast<std::uint64_t>(kWatchdog / kDt);
      },
      std::chrono::seconds(10), &why))
      << why;
  EXPECT_TRUE(fx.runner().unexpected_exits().empty());
}

}  // namespace
