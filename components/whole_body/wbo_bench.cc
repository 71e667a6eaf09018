// solve() of the whole-body optimiser for the 34-DoF humanoid (nu = 34,
// nj = 28) with two foot contacts: analytic (FloatingBaseWbo) and
// inequality-constrained (ContactQp). Random but physically shaped
// instances; run by hand, numbers depend on the machine's load.

#include <benchmark/benchmark.h>

#include <random>

#include "components/whole_body/contact_qp.h"
#include "components/whole_body/floating_base_wbo.h"

namespace {

using namespace skinwbc::whole_body;

constexpr int kNj = 28, kNc = 2, kNu = 6 + kNj;

void fill(WboInput& in, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Eigen::MatrixXd g(kNu, kNu);
  for (int i = 0; i < kNu; ++i)
    for (int j = 0; j < kNu; ++j) g(i, j) = n01(rng);
  in.mass_matrix = 0.05 * g * g.transpose() + Eigen::MatrixXd::Identity(kNu, kNu);
  in.mass_matrix.block<3, 3>(3, 3) += 60.0 * Eigen::Matrix3d::Identity();
  in.contact_points << 0.0, 0.0, 0.1, -0.1, 0.0, 0.0;
  in.initial_cops << 0.0, 0.0, 0.1, -0.1;
  for (int c = 0; c < kNc; ++c) {
    auto jb = in.contact_jacobian.block(6 * c, 0, 6, kNu);
    for (int i = 0; i < 6; ++i)
      for (int j = 6; j < kNu; ++j) jb(i, j) = 0.3 * n01(rng);
    jb.block<3, 3>(0, 3).setIdentity();
    jb.block<3, 3>(3, 0).setIdentity();
  }
  in.bias.setZero();
  in.bias(5) = 60.0 * 9.81;
  for (int j = 6; j < kNu; ++j) in.bias(j) = 5.0 * n01(rng);
  for (int j = 0; j < kNu; ++j) in.desired_acceleration(j) = 0.5 * n01(rng);
  in.dt = 0.002;
}

void BM_FloatingBaseWboSolve(benchmark::State& state) {
  FloatingBaseWbo wbo(kNj, kNc);
  WboInput in = wbo.make_input();
  WboOutput out = wbo.make_output();
  fill(in, 1);
  for (auto _ : state) {
    wbo.solve(in, out);
    benchmark::DoNotOptimize(out.joint_torque.data());
  }
}
BENCHMARK(BM_FloatingBaseWboSolve);

void BM_ContactQpSolve(benchmark::State& state) {
  ContactQpOptions qo;
  qo.torque_limit = Eigen::VectorXd::Constant(kNj, 150.0);
  ContactQp qp(kNj, kNc, {}, qo);
  WboInput in = qp.make_input();
  WboOutput out = qp.make_output();
  fill(in, 1);
  in.desired_cop << 0.08, 0.0;  // pushes the foot moments towards the sole edge
  for (auto _ : state) {
    qp.solve(in, out);
    benchmark::DoNotOptimize(out.joint_torque.data());
  }
  state.counters["active"] = out.active_constraints;
  state.counters["iterations"] = out.qp_iterations;
}
BENCHMARK(BM_ContactQpSolve);

}  // namespace

BENCHMARK_MAIN();
