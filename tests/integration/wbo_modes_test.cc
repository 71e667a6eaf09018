// The optimizer's control law as a process, fed by the test: in mode
// pd_id_cm, u = τ_ID + τ_PD + Σ_active τ_CM,j (Calandra eq. 13), joined
// by cycle over state, reference, τ_ID and every expert; an inactive expert
// adds nothing and the command waits for the last missing input.
#include <gtest/gtest.h>

#include <algorithm>

#include "tests/integration/harness.h"

using namespace skinwbc;
using Ms = std::chrono::milliseconds;

namespace {

TEST(WboModes, PdIdCmSumsTheActiveExpertsOfTheCycle) {
  test::TempDir dir;
  const std::string xml = R"(<graph name="wbo_modes_test">
  <!-- The test plays every other component. -->
  <component name="wbo" executable="skinwbc_wbo">
    <input topic="joint_state" type="JointState" optional="true"/>
    <input topic="reference" type="ReferenceSample" optional="true"/>
    <input topic="tau_id" type="JointTorques" optional="true"/>
    <input topic="tau_cm" type="ContactTorque" optional="true"/>
    <output topic="torque_command" type="TorqueCommand"/>
    <output topic="tracking" type="TrackingReport"/>
    <output topic="control_terms" type="ControlTerms"/>
    <param name="mode" value="pd_id_cm"/>
    <param name="n_experts" value="2"/>
    <param name="kp" value="40 40 20 20"/>
    <param name="kd" value="1 1 0.3 0.4"/>
    <param name="tau_max" value="84 84 34 20"/>
  </component>
</graph>)";
  test::GraphFixture fx(dir.write("g.xml", xml), 47);
  auto& part = fx.participant();
  runtime::Writer<msg::JointState> js(part, "joint_state", runtime::qos::kControl);
  runtime::Writer<msg::ReferenceSample> ref(part, "reference", runtime::qos::kControl);
  runtime::Writer<msg::JointTorques> id(part, "tau_id", runtime::qos::kControl);
  runtime::Writer<msg::ContactTorque> cm(part, "tau_cm", runtime::qos::kControl);
  runtime::Writer<msg::ContactTorque> cm2(part, "tau_cm", runtime::qos::kControl);
  runtime::Reader<msg::TorqueCommand> cmd(part, "torque_command", runtime::qos::kControl);
  ASSERT_TRUE(cmd.wait_matched(1, std::chrono::seconds(30)));
  fx.runner().wait_active(std::chrono::seconds(60));
  // The wbo goes active once its readers match our writers; our writers
  // match its readers on their own, maybe later, and a sample written
  // before that is lost (a CI run waited 10 s for cycle 0's command).
  ASSERT_TRUE(js.wait_matched(1, std::chrono::seconds(30)));
  ASSERT_TRUE(ref.wait_matched(1, std::chrono::seconds(30)));
  ASSERT_TRUE(id.wait_matched(1, std::chrono::seconds(30)));
  ASSERT_TRUE(cm.wait_matched(1, std::chrono::seconds(30)));
  ASSERT_TRUE(cm2.wait_matched(1, std::chrono::seconds(30)));

  const double kp[4] = {40, 40, 20, 20}, kd[4] = {1, 1, 0.3, 0.4};
  runtime::dds::GuardCondition never;
  runtime::InputWait wait(never);
  wait.attach(cmd);
  msg::JointState s{};
  msg::ReferenceSample r{};
  msg::JointTorques t{};
  msg::ContactTorque c0{}, c1{};
  msg::TorqueCommand u{};
  s.n_joints(4);
  r.n_joints(4);
  t.n_joints(4);
  c0.n_joints(4);
  c1.n_joints(4);
  c0.expert_id(0);
  c1.expert_id(1);
  for (std::uint64_t k = 0; k < 4; ++k) {
    for (int j = 0; j < 4; ++j) {
      s.position()[j] = 0.1 * j + 0.01 * k;
      s.velocity()[j] = -0.2 * j;
      r.position()[j] = 0.12 * j;
      r.velocity()[j] = 0.05;
      t.torque()[j] = 0.5 + j;
      c0.torque()[j] = 1.5;
      c1.torque()[j] = -0.25 * j;
    }
    c0.active(k % 2);  // expert 0 on odd cycles
    c1.active(1);
    s.cycle(k);
    r.cycle(k);
    t.cycle(k);
    c0.cycle(k);
    c1.cycle(k);
    js.write(s);
    ref.write(r);
    id.write(t);
    cm.write(c0);
    // No command before the second expert's sample of this cycle.
    EXPECT_FALSE(wait.wait(Ms(100)) && cmd.take(u)) << "command before all experts, cycle " << k;
    cm2.write(c1);
    while (!cmd.take(u)) ASSERT_TRUE(wait.wait(Ms(10000))) << "no command for cycle " << k;
    EXPECT_EQ(u.cycle(), k);
    for (int j = 0; j < 4; ++j) {
      double e = kp[j] * (r.position()[j] - s.position()[j]) + kd[j] * (r.velocity()[j] - s.velocity()[j]);
      e += t.torque()[j];
      if (c0.active()) e += c0.torque()[j];
      e += c1.torque()[j];
      EXPECT_DOUBLE_EQ(u.torque()[j], e) << "cycle " << k << " joint " << j;
    }
  }
}

}  // namespace
