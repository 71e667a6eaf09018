// Calandra Table I's first claim on the simulated arm: adding the
// inverse-dynamics term (eq. 12, u = tau_ID + tau_PD) to the same PD gains
// tracks better than PD alone on every joint with no obstacle — even with
// the ID model's masses and inertias 20 % wrong, as a real robot's CAD is.
// Separate processes (sim, trajectory, ID model, optimizer) in lock-step.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "tests/integration/harness.h"

using namespace skinwbc;
using runtime::LifecycleState;

namespace {

msg::TrackingReport run(bool with_id, int domain) {
  std::string xml = test::arm_graph_xml(
      5.0, "", with_id ? "<param name=\"mode\" value=\"pd_id\"/><input topic=\"tau_id\" type=\"JointTorques\"/>"
              : "<param name=\"mode\" value=\"pd\"/>");
  if (with_id) {
    const std::string from = "<param name=\"expect_readers\" value=\"2\"/>";
    xml.replace(xml.find(from), from.size(), "<param name=\"expect_readers\" value=\"3\"/>");
    xml.replace(xml.find("</graph>"), 8, R"(  <component name="id_model" executable="skinwbc_id_model" slot="id_model" strength="10">
    <input topic="joint_state" type="JointState"/>
    <input topic="reference" type="ReferenceSample"/>
    <output topic="tau_id" type="JointTorques"/>
    <param name="mass_scale" value="1.2"/>
  </component>
</graph>)");
  }
  test::TempDir dir;
  test::GraphFixture fx(dir.write("g.xml", xml), domain);
  runtime::Reader<msg::TrackingReport> reports(fx.participant(), "tracking", runtime::qos::kStatus);
  fx.runner().wait_active(std::chrono::seconds(60));
  EXPECT_TRUE(fx.wait_state("sim", LifecycleState::kFinished, std::chrono::seconds(120)));
  msg::TrackingReport r{}, got{};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (r.cycle() != 5000 && std::chrono::steady_clock::now() < deadline) {
    while (reports.take(got)) {
      if (got.cycle() == 5000) r = got;
    }
    if (r.cycle() != 5000) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(r.cycle(), 5000u) << "no tracking report for the last cycle";
  EXPECT_TRUE(fx.runner().unexpected_exits().empty());
  return r;
}

TEST(PdId, InverseDynamicsTermBeatsPdAloneOnEveryJoint) {
  const auto pd = run(false, 43);
  const auto pd_id = run(true, 44);
  for (int j = 0; j < 4; ++j) {
    std::printf("joint %d: mean |e| PD %.3f deg, PD+ID %.3f deg\n", j,
                pd.mean_abs_error()[j] * 180 / M_PI, pd_id.mean_abs_error()[j] * 180 / M_PI);
    EXPECT_LT(pd_id.mean_abs_error()[j], pd.mean_abs_error()[j]) << "joint " << j;
  }
}

}  // namespace
