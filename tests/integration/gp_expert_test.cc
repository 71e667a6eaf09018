// The GP contact-expert process on real DDS: it joins state, wrench and the
// gating mask by cycle, predicts tau_CM with the trained model exactly as
// the library does when its expert is active, publishes zero otherwise,
// and refuses a model of the wrong dimension at start-up.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>

#include "components/gp/gp_model_file.h"
#include "components/gp/gp_regression.h"
#include "tests/integration/harness.h"

using namespace skinwbc;
using Ms = std::chrono::milliseconds;

namespace {

gp::GpModel train_model(int inputs) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int n = 60;
  Eigen::MatrixXd X(n, inputs), Y(n, 4);
  for (int i = 0; i < n; ++i) {
    for (int d = 0; d < inputs; ++d) X(i, d) = u(rng);
    for (int p = 0; p < 4; ++p) Y(i, p) = std::sin(2 * X(i, p)) * X(i, 4 + p % 3);
  }
  gp::TrainOptions opt;
  opt.restarts = 1;
  opt.max_iterations = 50;
  return gp::GpModel::train(X, Y, opt);
}

std::string graph(const std::string& model) {
  return R"(<graph name="gp_expert_test">
  <!-- The test writes the expert's inputs and reads its output. -->
  <component name="expert" executable="skinwbc_gp_expert">
    <input topic="joint_state" type="JointState" optional="true"/>
    <input topic="ft" type="Wrench" optional="true"/>
    <input topic="experts" type="ExpertActivation" optional="true"/>
    <output topic="tau_cm" type="ContactTorque"/>
    <param name="expert_id" value="1"/>
    <param name="model" value=")" + model + R"("/>
  </component>
</graph>)";
}

TEST(GpExpert, PredictsWhenActiveZeroOtherwiseJoinedByCycle) {
  test::TempDir dir;
  const gp::GpModel model = train_model(7);
  const std::string path = dir.path() + "/expert1.gp";
  gp::save_model(model, path);
  const gp::GpModel reference = gp::load_model(path, 7, 4);
  gp::GpWorkspace ws(reference);

  test::GraphFixture fx(dir.write("g.xml", graph(path)), 45);
  runtime::Writer<msg::JointState> js(fx.participant(), "joint_state", runtime::qos::kControl);
  runtime::Writer<msg::Wrench> ft(fx.participant(), "ft", runtime::qos::kControl);
  runtime::Writer<msg::ExpertActivation> gate(fx.participant(), "experts", runtime::qos::kControl);
  runtime::Reader<msg::ContactTorque> out(fx.participant(), "tau_cm", runtime::qos::kControl);
  // Every writer matched on our side too: a sample written before that is
  // lost, and the expert would wait for its cycle forever.
  ASSERT_TRUE(js.wait_matched(1, std::chrono::seconds(30)));
  ASSERT_TRUE(ft.wait_matched(1, std::chrono::seconds(30)));
  ASSERT_TRUE(gate.wait_matched(1, std::chrono::seconds(30)));
  ASSERT_TRUE(out.wait_matched(1, std::chrono::seconds(30)));
  fx.runner().wait_active(std::chrono::seconds(60));

  runtime::dds::GuardCondition never;
  runtime::InputWait wait(never);
  wait.attach(out);
  msg::JointState s{};
  msg::Wrench w{};
  msg::ExpertActivation g{};
  msg::ContactTorque t{};
  s.n_joints(4);
  for (std::uint64_t k = 0; k < 8; ++k) {
    double x[7];
    for (int j = 0; j < 4; ++j) x[j] = s.position()[j] = 0.1 * static_cast<double>(j) - 0.05 * k;
    for (int i = 0; i < 3; ++i) x[4 + i] = w.force()[i] = 0.2 * static_cast<double>(i + 1) - 0.1 * k;
    const bool active = k % 3 != 0;
    g.mask(active ? 0b10u : 0b01u);  // bit 1 is this expert; bit 0 another one
    s.cycle(k);
    w.cycle(k);
    g.cycle(k);
    js.write(s);  // the state first: the expert waits for the rest of its cycle
    gate.write(g);
    ft.write(w);
    while (!out.take(t)) ASSERT_TRUE(wait.wait(Ms(10000))) << "no tau_cm for cycle " << k;
    EXPECT_EQ(t.cycle(), k);
    EXPECT_EQ(t.expert_id(), 1u);
    EXPECT_EQ(t.active(), active ? 1u : 0u);
    double mean[4], var[4];
    reference.predict(x, mean, var, ws);
    for (int j = 0; j < 4; ++j) {
      if (active) {
        EXPECT_EQ(t.torque()[j], mean[j]) << "cycle " << k << " joint " << j;
        EXPECT_EQ(t.variance()[j], var[j]);
        EXPECT_GT(t.variance()[j], 0.0);
      } else {
        EXPECT_EQ(t.torque()[j], 0.0);
      }
    }
  }
}

TEST(GpExpert, RefusesAModelOfTheWrongDimension) {
  test::TempDir dir;
  const std::string path = dir.path() + "/wrong.gp";
  gp::save_model(train_model(8), path);  // 8 inputs, the expert wants 7
  std::string out;
  const int rc = test::run_capture(test::bin_dir() + "/skinwbc_gp_expert --graph " +
                                       dir.write("g.xml", graph(path)) + " --name expert --domain 46",
                                   out);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find(path), std::string::npos) << out;
  EXPECT_NE(out.find("8 inputs, expected 7"), std::string::npos) << out;
}

TEST(GpExpert, TrainToolWritesTheModelTheLibraryWouldFromTheSameCsv) {
  test::TempDir dir;
  std::string csv = "q0,q1,q2,q3,fx,fy,fz,t0,t1,t2,t3\n";
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  char buf[64];
  for (int i = 0; i < 50; ++i) {
    double x[7];
    for (double& v : x) v = u(rng);
    const double y[4] = {std::sin(2 * x[0]) * x[4], x[1] * x[5], std::cos(x[2]) * x[6], x[3]};
    for (int d = 0; d < 7; ++d) {
      std::snprintf(buf, sizeof buf, "%.6f,", x[d]);
      csv += buf;
    }
    std::snprintf(buf, sizeof buf, "%.6f,%.6f,%.6f,%.6f\n", y[0], y[1], y[2], y[3]);
    csv += buf;
  }
  const std::string data = dir.write("train.csv", csv);
  const std::string model_path = dir.path() + "/e0.gp";
  std::string out;
  const int rc = test::run_capture(test::bin_dir() + "/skinwbc_train gp --csv " + data +
                                       " --inputs q0,q1,q2,q3,fx,fy,fz --outputs t0,t1,t2,t3 --out " +
                                       model_path + " --restarts 1 --seed 9",
                                   out);
  ASSERT_EQ(rc, 0) << out;
  const gp::GpModel from_tool = gp::load_model(model_path, 7, 4);

  // The same data through the library, parsed the way the tool reads it.
  Eigen::MatrixXd X(50, 7), Y(50, 4);
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  for (int i = 0; i < 50 && std::getline(in, line); ++i) {
    std::istringstream ls(line);
    std::string f;
    for (int c = 0; c < 11 && std::getline(ls, f, ','); ++c) {
      (c < 7 ? X(i, c) : Y(i, c - 7)) = std::strtod(f.c_str(), nullptr);
    }
  }
  gp::TrainOptions opt;
  opt.restarts = 1;
  opt.seed = 9;
  const gp::GpModel direct = gp::GpModel::train(X, Y, opt);
  gp::GpWorkspace wa(from_tool), wb(direct);
  const double q[7] = {0.1, -0.2, 0.3, 0.0, 0.5, -0.5, 0.25};
  double ma[4], mb[4];
  from_tool.predict(q, ma, nullptr, wa);
  direct.predict(q, mb, nullptr, wb);
  for (int j = 0; j < 4; ++j) EXPECT_EQ(ma[j], mb[j]) << "output " << j;

  // A CSV with a non-numeric field: exit 2, file:line and column named.
  const std::string bad = dir.write("bad.csv", "q0,t0\n1,2\n3,x\n");
  ASSERT_EQ(test::run_capture(test::bin_dir() + "/skinwbc_train gp --csv " + bad +
                                  " --inputs q0 --outputs t0 --out " + dir.path() + "/b.gp",
                              out),
            2);
  EXPECT_NE(out.find(bad + ":3: column 't0': 'x' is not a finite number"), std::string::npos) << out;
}

}  // namespace
