// A NaN/Inf or wrong-sized torque command must be rejected by the sim and
// counted, never applied. Here the test process itself is the controller:
// it holds the arm with gravity compensation over DDS and slips bad commands
// into the stream.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "sim/arm_model.h"
#include "sim/arm_params.h"
#include "tests/integration/harness.h"

using namespace skinwbc;
using runtime::LifecycleState;

namespace {

TEST(NanCommand, RejectedCountedAndNeverApplied) {
  test::TempDir dir;
  const auto graph = dir.write("sim.xml", R"(<graph name="nan_test">
  <component name="sim" executable="skinwbc_sim">
    <!-- the test writes the commands -->
    <input topic="torque_command" type="TorqueCommand" optional="true"/>
    <output topic="joint_state" type="JointState"/>
    <param name="mode" value="lockstep"/>
    <param name="duration" value="0.5"/>
    <param name="expect_readers" value="1"/>
    <param name="encoder_noise" value="0"/>
    <param name="velocity_noise" value="0"/>
    <param name="status_period" value="0.01"/>
  </component>
</graph>)");
  test::GraphFixture fx(graph, 34, {"sim"});
  runtime::Reader<msg::JointState> states(fx.participant(), "joint_state", runtime::qos::kControl);
  runtime::Writer<msg::TorqueCommand> commands(fx.participant(), "torque_command",
                                               runtime::qos::kControl);
  ASSERT_TRUE(commands.wait_matched(1, std::chrono::seconds(30)));
  fx.runner().wait_active(std::chrono::seconds(60));

  const auto params = sim::icub_left_arm();
  const sim::ArmModel model(params);
  runtime::dds::GuardCondition never;
  runtime::InputWait wait(never);
  wait.attach(states);
  msg::JointState st{};
  msg::TorqueCommand cmd{};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  int bad_sent = 0;
  std::uint64_t last = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (last < 500 && std::chrono::steady_clock::now() < deadline) {
    if (!states.take(st)) {
      wait.wait(std::chrono::milliseconds(20));
      continue;
    }
    last = st.cycle();
    for (int j = 0; j < 4; ++j) ASSERT_TRUE(std::isfinite(st.position()[j])) << "cycle " << last;
    // Gravity compensation at the measured posture: the arm should hold.
    sim::ArmModel::Vec q{};
    for (int j = 0; j < 4; ++j) q[j] = st.position()[j];
    const auto g = model.gravity_torque(q);
    cmd.cycle(st.cycle());
    cmd.sim_time(st.sim_time());
    cmd.source_stamp_ns(st.stamp_ns());
    cmd.n_joints(4);
    for (int j = 0; j < 4; ++j) cmd.torque()[j] = g[j];
    if (st.cycle() == 100 || st.cycle() == 200 || st.cycle() == 300) {
      // A bad command first; the sim holds the last good one for this step.
      msg::TorqueCommand bad = cmd;
      if (st.cycle() == 100) bad.torque()[1] = nan;
      if (st.cycle() == 200) bad.torque()[3] = -inf;
      if (st.cycle() == 300) bad.n_joints(3);
      commands.write(bad);
      ++bad_sent;
      continue;  // the sim steps with the held command and sends cycle+1
    }
    commands.write(cmd);
  }
  ASSERT_EQ(bad_sent, 3);
  ASSERT_TRUE(fx.wait_state("sim", LifecycleState::kFinished, std::chrono::seconds(30)));
  const auto* s = fx.runner().status("sim");
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->rejected_inputs(), 3u);
  // Held by gravity compensation, with one-cycle holds at the bad commands:
  // the arm stayed where it started.
  for (int j = 0; j < 4; ++j) {
    EXPECT_NEAR(st.position()[j], params.q0[j], 0.02) << "joint " << j;
    EXPECT_LT(std::abs(st.velocity()[j]), 0.1) << "joint " << j;
  }
  EXPECT_EQ(s->flags() & runtime::status_flags::kDamping, 0u);
}

}  // namespace
