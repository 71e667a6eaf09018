// The arm pushing the 1 L bottle with the whole sensing pipeline as separate
// processes (sim with skin and F/T, skin reader, F/T reader, gating,
// trajectory, PD optimizer) in lock-step, against the same graph without the
// bottle: the pipeline must flow end to end and the contact must show in the
// physics (the arm's tracking). Skin detection of this contact is the open
// part of issue 3 (see the end of the test).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "tests/integration/harness.h"

using namespace skinwbc;
using runtime::LifecycleState;

namespace {

#ifndef SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS
#error "SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS must be defined by the build"
#endif

struct RunResult {
  std::uint64_t gating_samples = 0, gating_active = 0, first_active = 0;
  double skin_sum_max = 0.0;
  msg::TrackingReport report{};
};

RunResult run_bottle_graph(bool obstacle, int domain) {
  RunResult r;
  // The shipped graph, shortened to 9 s of sim time.
  std::ifstream in(std::string(SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS) + "/arm_pd_bottle.xml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string xml = ss.str();
  const std::string from = "<param name=\"duration\" value=\"10\"/>";
  const auto pos = xml.find(from);
  EXPECT_NE(pos, std::string::npos);
  if (pos == std::string::npos) return r;
  xml.replace(pos, from.size(), "<param name=\"duration\" value=\"9\"/>");
  if (!obstacle) xml.replace(xml.find("water_bottle_1l"), 15, "none");
  test::TempDir dir;
  test::GraphFixture fx(dir.write("bottle.xml", xml), domain);
  runtime::Reader<msg::TrackingReport> reports(fx.participant(), "tracking", runtime::qos::kStatus);
  runtime::Reader<msg::ExpertActivation> experts(fx.participant(), "experts", runtime::qos::kControl);
  runtime::Reader<msg::SkinActivation> skin(fx.participant(), "skin", runtime::qos::kControl);
  runtime::Reader<msg::Wrench> ft(fx.participant(), "ft", runtime::qos::kControl);
  fx.runner().wait_active(std::chrono::seconds(60));

  // Follow the streams while the graph runs (they are volatile, per cycle;
  // a sample this reader misses does not change the maxima much).
  std::uint64_t active_cycles = 0, first_active = 0, samples = 0;
  double max_skin = 0.0, max_f = 0.0, f_start = -1.0, max_sum = 0.0;
  std::uint64_t skin_cycles = 0, first_skin = 0;
  msg::ExpertActivation e{};
  msg::SkinActivation s{};
  msg::Wrench w{};
  runtime::dds::GuardCondition never;
  runtime::InputWait wait(never);
  wait.attach(experts);
  wait.attach(skin);
  wait.attach(ft);
  auto drain = [&] {
    while (experts.take(e)) {
      ++samples;
      if (e.mask() != 0) {
        if (active_cycles == 0) first_active = e.cycle();
        ++active_cycles;
      }
    }
    while (skin.take(s)) {
      max_skin = std::max(max_skin, s.max());
      max_sum = std::max(max_sum, s.sum());
      if (s.sum() > 1.0) ++skin_cycles;
      if (s.active() > 0 && first_skin == 0) first_skin = s.cycle();
    }
    while (ft.take(w)) {
      const double f = std::sqrt(w.force()[0] * w.force()[0] + w.force()[1] * w.force()[1] +
                                 w.force()[2] * w.force()[2]);
      if (f_start < 0) f_start = f;
      max_f = std::max(max_f, f);
    }
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(180);
  bool finished = false;
  while (!finished && std::chrono::steady_clock::now() < deadline) {
    wait.wait(std::chrono::milliseconds(20));
    drain();
    fx.runner().poll();
    const auto* st = fx.runner().status("sim");
    finished = st != nullptr && static_cast<LifecycleState>(st->state()) == LifecycleState::kFinished;
    EXPECT_TRUE(fx.runner().unexpected_exits().empty());
    if (!fx.runner().unexpected_exits().empty()) return r;
  }
  EXPECT_TRUE(finished) << "the sim did not finish its 9 s";
  drain();
  msg::TrackingReport rep{};
  bool got = false;
  const auto rep_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!got && std::chrono::steady_clock::now() < rep_deadline) {
    while (reports.take(rep)) {
      if (rep.cycle() == 9000) {
        r.report = rep;
        got = true;
      }
    }
    if (!got) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(got) << "no tracking report for the last cycle";
  r.first_active = first_active;
  r.gating_samples = samples;
  r.gating_active = active_cycles;
  r.skin_sum_max = max_sum;
  std::printf("skin: sum max %.3f, %llu cycles with sum > 1, first active taxel at cycle %llu\n",
              max_sum, static_cast<unsigned long long>(skin_cycles),
              static_cast<unsigned long long>(first_skin));
  std::printf("gating: %llu samples, %llu active, first at cycle %llu; skin max %.3f; |F| max %.2f N\n",
              static_cast<unsigned long long>(samples), static_cast<unsigned long long>(active_cycles),
              static_cast<unsigned long long>(first_active), max_skin, max_f);
  return r;
}

TEST(BottleGraph, SixProcessesRunAndTheBottleChangesTheMotion) {
  const RunResult free_run = run_bottle_graph(false, 41);
  const RunResult bottle = run_bottle_graph(true, 42);
  // The sensing pipeline flowed: the gating answered nearly every cycle
  // after the F/T tare (200) and skin calibration (50); a sample this test
  // missed on its volatile reader is not one the gating missed.
  EXPECT_GT(bottle.gating_samples, 6000u);
  EXPECT_GT(free_run.gating_samples, 6000u);
  // The contact is physical: pushing the dynamic bottle changes the arm's
  // tracking (lock-step: both runs are otherwise bit-identical functions
  // of the graph), and costs accuracy on at least one joint.
  bool differs = false, worse = false;
  for (int j = 0; j < 4; ++j) {
    std::printf("joint %d: max |e| free %.3f deg, with bottle %.3f deg\n", j,
                free_run.report.max_abs_error()[j] * 180 / M_PI,
                bottle.report.max_abs_error()[j] * 180 / M_PI);
    differs = differs || bottle.report.mean_abs_error()[j] != free_run.report.mean_abs_error()[j];
    worse = worse || bottle.report.max_abs_error()[j] > 1.1 * free_run.report.max_abs_error()[j];
  }
  EXPECT_TRUE(differs);
  EXPECT_TRUE(worse);
  // Felt by the skin and reported by the gating, once the arm reaches the
  // bottle (it starts clear of it and ramps up over the first second), and
  // for a sustained time (the gating needs 20 frames above threshold).
  EXPECT_EQ(free_run.gating_active, 0u) << "spurious taxels fooled the gating";
  EXPECT_LT(free_run.skin_sum_max, 2.0) << "spurious taxels add up like a contact";
  EXPECT_GT(bottle.skin_sum_max, 4.0);
  EXPECT_GT(bottle.gating_active, 200u);
  EXPECT_GT(bottle.first_active, 500u);
}

}  // namespace
