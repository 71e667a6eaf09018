// The arm graph as separate processes on real DDS in lock-step: the PD
// optimizer must track the reference within a bound derived from the
// physics, and two runs must give bit-identical results.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "components/trajectory/periodic_trajectory.h"
#include "sim/arm_model.h"
#include "sim/arm_params.h"
#include "tests/integration/harness.h"

using namespace skinwbc;
using runtime::LifecycleState;

namespace {

constexpr double kDuration = 5.0;  // s of sim time
constexpr double kDt = 0.001;
constexpr std::uint64_t kLastCycle = 5000;
const double kKp[4] = {40, 40, 20, 20};  // as in arm_graph_xml()

struct RunResult {
  msg::TrackingReport report{};
  msg::JointState final_state{};
};

RunResult run_arm_graph(int domain) {
  test::TempDir dir;
  const auto graph = dir.write("arm.xml", test::arm_graph_xml(kDuration));
  test::GraphFixture fx(graph, domain);
  runtime::Reader<msg::TrackingReport> reports(fx.participant(), "tracking", runtime::qos::kStatus);
  runtime::Reader<msg::JointState> states(fx.participant(), "joint_state", runtime::qos::kControl);
  fx.runner().wait_active(std::chrono::seconds(60));
  EXPECT_TRUE(fx.wait_state("sim", LifecycleState::kFinished, std::chrono::seconds(120)));

  RunResult r;
  bool got_report = false, got_state = false;
  msg::TrackingReport rep{};
  msg::JointState st{};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  runtime::dds::GuardCondition never;
  runtime::InputWait wait(never);
  wait.attach(reports);
  wait.attach(states);
  while ((!got_report || !got_state) && std::chrono::steady_clock::now() < deadline) {
    while (reports.take(rep)) {
      if (rep.cycle() == kLastCycle) {
        r.report = rep;
        got_report = true;
      }
    }
    while (states.take(st)) {
      if (st.cycle() == kLastCycle) {
        r.final_state = st;
        got_state = true;
      }
    }
    if (!got_report || !got_state) wait.wait(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(got_report) << "no tracking report for cycle " << kLastCycle;
  EXPECT_TRUE(got_state) << "no joint state for cycle " << kLastCycle;
  EXPECT_TRUE(fx.runner().unexpected_exits().empty());
  return r;
}

// The bound. Under PD alone the feedback term must supply every torque the
// motion needs: K_P e + K_D ė ≈ τ_ID(q_des, q̇_des, q̈_des) + b q̇_des (rigid
// body terms plus the sim's viscous joint friction b). So the tracking error
// is about |τ_needed| / K_P; its mean cannot exceed the peak of that ratio,
// and its peak can exceed it only by the overshoot of the closed loop
// (ζ ≈ 0.5 here: < 20 %) plus coupling between joints: we allow 50 %.
std::array<double, 4> quasi_static_bound() {
  const auto params = sim::icub_left_arm();
  sim::ArmModel model(params);
  trajectory::PeriodicTrajectory traj({{-0.5235988, 0.5235988, 0.0, 0.7853982},
                                       {0.35, 0.35, 0.45, 0.45},
                                       {0.4, 0.3, 0.5, 0.4},
                                       {0, 0, 0, 0},
                                       1.0});
  std::array<double, 4> bound{};
  for (std::uint64_t k = 0; k <= kLastCycle; ++k) {
    sim::ArmModel::Vec q{}, qd{}, qdd{};
    traj.sample(static_cast<double>(k) * kDt, q.data(), qd.data(), qdd.data());
    const auto tau = model.inverse_dynamics(q, qd, qdd);
    for (int j = 0; j < 4; ++j) {
      const double need = std::abs(tau[j]) + params.joints[j].viscous_friction * std::abs(qd[j]);
      bound[j] = std::max(bound[j], need / kKp[j]);
    }
  }
  return bound;
}

TEST(ArmTracking, PdTracksWithinPhysicalBoundAndIsDeterministic) {
  const auto a = run_arm_graph(31);
  const auto bound = quasi_static_bound();
  constexpr double kDeg = 180.0 / M_PI;
  ASSERT_EQ(a.report.n_joints(), 4u);
  EXPECT_EQ(a.report.samples(), kLastCycle + 1);
  for (int j = 0; j < 4; ++j) {
    SCOPED_TRACE("joint " + std::string(sim::ArmParams::kJointNames[j]));
    const double mean = a.report.mean_abs_error()[j];
    const double peak = a.report.max_abs_error()[j];
    std::printf("joint %-15s mean |e| %.3f deg, max %.3f deg, bound %.3f deg\n",
                sim::ArmParams::kJointNames[j], mean * kDeg, peak * kDeg, bound[j] * kDeg);
    EXPECT_LT(mean, bound[j]);
    EXPECT_LT(peak, 1.5 * bound[j]);
    // It is feedback, not a replay: PD alone must leave an error of at least
    // the encoder noise (2e-4 rad), and it tracked: far below the amplitude.
    EXPECT_GT(mean, 2e-4);
  }
  for (int j = 0; j < 4; ++j) EXPECT_TRUE(std::isfinite(a.final_state.position()[j]));

  // Lock-step makes the whole run a function of the graph and the seed.
  const auto b = run_arm_graph(32);
  EXPECT_EQ(std::memcmp(a.report.mean_abs_error().data(), b.report.mean_abs_error().data(),
                        4 * sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(a.report.max_abs_error().data(), b.report.max_abs_error().data(),
                        4 * sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(a.final_state.position().data(), b.final_state.position().data(),
                        4 * sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(a.final_state.velocity().data(), b.final_state.velocity().data(),
                        4 * sizeof(double)), 0);
  EXPECT_EQ(a.final_state.sim_time(), b.final_state.sim_time());
}

}  // namespace
