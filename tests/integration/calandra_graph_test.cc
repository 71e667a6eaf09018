// The full mixture-of-contacts graph in lock-step, every component its own
// process: sim with skin, F/T and the 1 L bottle; trajectory; skin and F/T
// readers; threshold gating over two skin regions; two GP contact experts;
// the rigid-body ID model with the CAD 20 % off; the optimizer running
// u = τ_ID + τ_PD + Σ τ_CM,j (Calandra eq. 13).
//
// 1. A PD+ID run against the bottle is recorded (as in sec. IV-C) and each
//    expert's GP is trained on [q, F] ↦ u − τ_ID over the cycles the gating
//    gave it.
// 2. The same run with PD+ID+CM, twice: the two runs are bit-identical,
//    the gating selects the expert of the touched region and never the
//    other, and the contact model lowers the tracking error of the joints
//    the bottle loads.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "components/experiment/analysis.h"
#include "components/experiment/calandra_runs.h"
#include "tests/integration/harness.h"

using namespace skinwbc;

namespace {

constexpr int kDomain = 49;

TEST(CalandraGraph, TwoExpertsLowerTheErrorTheBottleCauses) {
  test::TempDir dir;
  experiment::Options o;
  o.duration = 5.0;  // the bottle is first touched at about 1 s, and then for ~1.4 s
  o.out = dir.path();
  o.graph = std::string(SKINWBC_SOURCE_DEPLOY_DIR_FOR_TESTS) + "/arm_calandra.xml";
  o.domain = kDomain;
  o.experts = 2;
  o.max_samples = 250;
  o.restarts = 0;  // the default start point: enough here, and quick
  for (const char* sub : {"/graphs", "/logs", "/models"}) experiment::make_dir(o.out + sub);

  experiment::RunSpec train;
  train.tag = "train";
  train.controller = "pd_id";
  train.obstacle = "water_bottle_1l";
  train.seed = 1001;
  const auto rec = experiment::run_graph(o, train);
  ASSERT_TRUE(rec.complete) << "every cycle's terms are recorded in lock-step";
  std::printf("training record: %zu terms, %zu F/T cycles missing, %zu gating cycles missing\n",
              rec.terms.size(), rec.missing_ft, rec.missing_experts);

  // The skin's two regions are the proximal and distal halves of the
  // forearm (taxel j = ring·24 + k, docs/SIM_SENSORS.md); the bottle stands
  // under the distal half.
  const auto proximal = experiment::contact_training_set(rec.terms, rec.ft, rec.experts, 0, 2, 250);
  const auto distal = experiment::contact_training_set(rec.terms, rec.ft, rec.experts, 1, 2, 250);
  std::printf("gating: expert 0 (proximal) on %zu cycles, expert 1 (distal) on %zu cycles\n",
              proximal.active_cycles, distal.active_cycles);
  EXPECT_EQ(proximal.active_cycles, 0u) << "nothing touches the proximal half";
  ASSERT_GT(distal.active_cycles, 500u) << "the bottle loads the distal half for over 0.5 s";
  // Expert 0 never had data of its own; it runs on the distal set as a
  // stand-in, and must stay unselected.
  const std::string m0 = o.out + "/models/expert0.model", m1 = o.out + "/models/expert1.model";
  experiment::train_and_save(distal.x, distal.y, o, m0, "expert 0 (stand-in)");
  experiment::train_and_save(distal.x, distal.y, o, m1, "expert 1");

  experiment::RunSpec cm = train;
  cm.tag = "cm_a";
  cm.controller = "pd_id_cm";
  cm.seed = 1;
  cm.cm_models = {m0, m1};
  const auto a = experiment::run_graph(o, cm);
  cm.tag = "cm_b";
  const auto b = experiment::run_graph(o, cm);
  experiment::RunSpec id = train;
  id.tag = "id";
  id.seed = 1;
  const auto base = experiment::run_graph(o, id);
  ASSERT_TRUE(a.complete && b.complete && base.complete);

  // Lock-step: the same seeds give the same run, bit for bit.
  ASSERT_EQ(a.terms.size(), b.terms.size());
  for (std::size_t i = 0; i < a.terms.size(); ++i) {
    for (std::size_t j = 0; j < 4; ++j) {
      ASSERT_EQ(a.terms[i].u()[j], b.terms[i].u()[j]) << "cycle " << a.terms[i].cycle();
    }
  }

  std::size_t with_expert[2] = {0, 0};
  double tau_cm_max = 0.0;
  for (const auto& t : a.terms) {
    for (int e = 0; e < 2; ++e) with_expert[e] += (t.expert_mask() >> e) & 1u;
    for (std::size_t j = 0; j < 4; ++j) tau_cm_max = std::max(tau_cm_max, std::abs(t.tau_cm()[j]));
  }
  std::printf("PD+ID+CM: expert 0 added on %zu cycles, expert 1 on %zu; max |tau_CM| %.3f N m\n",
              with_expert[0], with_expert[1], tau_cm_max);
  EXPECT_EQ(with_expert[0], 0u);
  EXPECT_GT(with_expert[1], 300u) << "the bottle is touched for over 0.3 s";
  EXPECT_GT(tau_cm_max, 0.05) << "the contact model contributes a real torque";

  std::printf("mean |e| deg      PD+ID: %.3f %.3f %.3f %.3f\n", base.mean_abs_deg[0],
              base.mean_abs_deg[1], base.mean_abs_deg[2], base.mean_abs_deg[3]);
  std::printf("mean |e| deg   PD+ID+CM: %.3f %.3f %.3f %.3f\n", a.mean_abs_deg[0],
              a.mean_abs_deg[1], a.mean_abs_deg[2], a.mean_abs_deg[3]);
  // The bottle resists the shoulder roll and yaw (the joints that sweep the
  // forearm into it): there τ_CM must pay off. The contact lasts ~1.4 s of
  // the 5 s, so even a perfect model changes the run's mean by a fraction;
  // require a strict improvement, not a size.
  EXPECT_LT(a.mean_abs_deg[1], base.mean_abs_deg[1]) << "shoulder roll";
  EXPECT_LT(a.mean_abs_deg[2], base.mean_abs_deg[2]) << "shoulder yaw";
}

}  // namespace
