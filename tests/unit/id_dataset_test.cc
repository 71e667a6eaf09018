// Unit tests of the learned-ID data set builder (components/id/id_dataset.h)
// and of the pipeline it feeds: recorded terms -> [q, qd, qdd] -> u rows ->
// GP (components/gp) -> a model that predicts the arm's inverse dynamics.

#include "components/id/id_dataset.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "components/gp/gp_regression.h"
#include "sim/arm_params.h"
#include "sim/arm_rnea.h"
#include "tests/support/alloc_counter.h"

namespace skinwbc::id {
namespace {

constexpr double kDt = 1e-3;  // s, the sim's cycle
constexpr double kPi = 3.14159265358979323846;
using Joints = std::array<double, kIdJoints>;

// q_j(t) = c_j + a_j sin(ω_j t + φ_j) and its exact derivatives.
struct Sines {
  Joints c{-0.5, 0.6, 0.1, 0.8};
  Joints a{0.35, 0.35, 0.45, 0.45};
  Joints omega{2 * kPi * 0.25, 2 * kPi * 0.5, 2 * kPi * 0.25, 2 * kPi * 0.5};
  Joints phi{0.0, 1.0, 2.0, 0.5};
  void eval(double t, Joints& q, Joints& qd, Joints& qdd) const {
    for (int j = 0; j < kIdJoints; ++j) {
      const double s = std::sin(omega[j] * t + phi[j]), co = std::cos(omega[j] * t + phi[j]);
      q[j] = c[j] + a[j] * s;
      qd[j] = a[j] * omega[j] * co;
      qdd[j] = -a[j] * omega[j] * omega[j] * s;
    }
  }
  double qdd_peak() const {
    double m = 0;
    for (int j = 0; j < kIdJoints; ++j) m = std::max(m, a[j] * omega[j] * omega[j]);
    return m;
  }
};

msg::ControlTerms make_terms(std::uint64_t cycle, double t, const Joints& q, const Joints& qd,
                             const Joints& u) {
  msg::ControlTerms s{};
  s.n_joints(kIdJoints);
  s.cycle(cycle);
  s.sim_time(t);
  for (int j = 0; j < kIdJoints; ++j) {
    s.q()[j] = q[j];
    s.qd()[j] = qd[j];
    s.u()[j] = u[j];
  }
  return s;
}

// A recording of `cycles` cycles along `traj`, optionally with the sim's
// encoder and velocity noise (HardwareConfig defaults) on q and q̇. u is a
// tag that identifies the cycle (u_0 = cycle) unless `rnea` is given, in
// which case u_k = τ_ID(q(t_k), q̇(t_k), q̈(t_k + dt/2)): the torque held over
// the step that produces the step's acceleration.
std::vector<msg::ControlTerms> record(const Sines& traj, int cycles, double encoder_noise = 0,
                                      double velocity_noise = 0, std::uint64_t seed = 1,
                                      const sim::ArmRnea* rnea = nullptr) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<msg::ControlTerms> out;
  out.reserve(static_cast<std::size_t>(cycles));
  for (int k = 0; k < cycles; ++k) {
    const double t = k * kDt;
    Joints q, qd, qdd, q_mid, qd_mid, qdd_mid, u;
    traj.eval(t, q, qd, qdd);
    traj.eval(t + kDt / 2, q_mid, qd_mid, qdd_mid);
    if (rnea != nullptr) {
      rnea->compute(q.data(), qd.data(), qdd_mid.data(), u.data());
    } else {
      u = {static_cast<double>(k), 1.0, 2.0, 3.0};
    }
    for (int j = 0; j < kIdJoints; ++j) {
      q[j] += encoder_noise * normal(rng);
      qd[j] += velocity_noise * normal(rng);
    }
    out.push_back(make_terms(static_cast<std::uint64_t>(k), t, q, qd, u));
  }
  return out;
}

IdDatasetOptions every_cycle(int half_window = 40) {
  IdDatasetOptions o;
  o.half_window = half_window;
  o.stride = 1;
  o.max_samples = 1'000'000;
  return o;
}

// Largest |q̈_estimate − q̈_true(t_k + offset)| over the rows.
double max_qdd_error(const IdDataset& d, const Sines& traj, double offset) {
  double worst = 0;
  for (Eigen::Index r = 0; r < d.X.rows(); ++r) {
    Joints q, qd, qdd;
    traj.eval(static_cast<double>(d.cycles[static_cast<std::size_t>(r)]) * kDt + offset, q, qd, qdd);
    for (int j = 0; j < kIdJoints; ++j) {
      worst = std::max(worst, std::abs(d.X(r, 2 * kIdJoints + j) - qdd[j]));
    }
  }
  return worst;
}

TEST(IdDataset, RowsAreQQdQddAndTheCyclesCommand) {
  const Sines traj;
  const auto terms = record(traj, 500);
  const IdDataset d = build_id_dataset(terms, every_cycle(10));
  ASSERT_EQ(d.X.cols(), kIdInputs);
  ASSERT_EQ(d.Y.cols(), kIdOutputs);
  // Cycles k−w+1 … k+w must exist: k from w−1 = 9 to 500 − w − 1 = 489.
  ASSERT_EQ(d.X.rows(), 500 - 2 * 10 + 1);
  ASSERT_EQ(d.cycles.size(), static_cast<std::size_t>(d.X.rows()));
  EXPECT_EQ(d.cycles.front(), 9u);
  EXPECT_EQ(d.cycles.back(), 489u);
  for (Eigen::Index r = 0; r < d.X.rows(); ++r) {
    const auto& s = terms[d.cycles[static_cast<std::size_t>(r)]];
    for (int j = 0; j < kIdJoints; ++j) {
      ASSERT_EQ(d.X(r, j), s.q()[j]);
      ASSERT_EQ(d.X(r, kIdJoints + j), s.qd()[j]);
      ASSERT_EQ(d.Y(r, j), s.u()[j]);  // u_k, the command held over t_k → t_{k+1}
    }
    ASSERT_EQ(d.Y(r, 0), static_cast<double>(d.cycles[static_cast<std::size_t>(r)]));
  }
}

TEST(IdDataset, RecoversAccelerationOfSinesAtTheStepMidpoint) {
  const Sines traj;
  const auto terms = record(traj, 3000);
  // Narrow window: the fit's own bias ω² dt² (Σ τ⁴ / Σ τ²)/6 is 2.4e-5 of
  // the peak at w = 5, so the half-step alignment shows: q̈ at t_k is off by
  // q⃛ dt/2 (~7e-3 rad/s² here), some 65 times more.
  const IdDataset narrow = build_id_dataset(terms, every_cycle(5));
  const double peak = traj.qdd_peak();
  const double mid = max_qdd_error(narrow, traj, kDt / 2);
  const double at_k = max_qdd_error(narrow, traj, 0.0);
  std::printf("w = 5: max |qdd error| %.3g at t_k + dt/2, %.3g at t_k (peak qdd %.3g)\n", mid,
              at_k, peak);
  EXPECT_LT(mid, 3e-5 * peak);
  EXPECT_GT(at_k, 20 * mid);
  // The default window: bias ω² dt² (Σ τ⁴ / Σ τ²)/6 = 1.6e-3 relative at π rad/s.
  const IdDataset wide = build_id_dataset(terms, every_cycle(IdDatasetOptions{}.half_window));
  const double err = max_qdd_error(wide, traj, kDt / 2);
  std::printf("w = 40: max |qdd error| %.3g rad/s^2 noise-free\n", err);
  EXPECT_LT(err, 2e-3 * peak);
}

TEST(IdDataset, AccelerationNoiseFromSimVelocityNoiseIsAsPredicted) {
  // HardwareConfig defaults: encoder 2e-4 rad, velocity 5e-3 rad/s. The
  // default w = 40 predicts σ_q̈ = 5e-3 / (1e-3 · √42660) = 0.0242 rad/s².
  const Sines traj;
  const auto terms = record(traj, 6000, 2e-4, 5e-3, 7);
  const IdDataset d = build_id_dataset(terms, every_cycle());
  double sum2 = 0;
  long count = 0;
  for (Eigen::Index r = 0; r < d.X.rows(); ++r) {
    Joints q, qd, qdd;
    traj.eval(static_cast<double>(d.cycles[static_cast<std::size_t>(r)]) * kDt + kDt / 2, q, qd, qdd);
    for (int j = 0; j < kIdJoints; ++j) {
      const double e = d.X(r, 2 * kIdJoints + j) - qdd[j];
      sum2 += e * e;
      ++count;
    }
  }
  const double rms = std::sqrt(sum2 / static_cast<double>(count));
  const double predicted = 5e-3 / (kDt * std::sqrt(80.0 * (80.0 * 80.0 - 1.0) / 12.0));
  std::printf("qdd error rms %.4f rad/s^2 with sim noise (predicted %.4f; smallest peak qdd %.2f)\n",
              rms, predicted, 0.35 * traj.omega[0] * traj.omega[0]);
  EXPECT_GT(rms, 0.8 * predicted);
  EXPECT_LT(rms, 1.2 * predicted);
  EXPECT_LT(rms, 0.05 * 0.35 * traj.omega[0] * traj.omega[0]);  // well below the motion
}

TEST(IdDataset, SkipsWindowsAcrossGapsRepeatsNansAndRestarts) {
  const Sines traj;
  const int w = 10;
  auto terms = record(traj, 2000);
  // A missing cycle (500), a NaN sample (cycle 900), a repeated cycle (1300)
  // and a restart (cycle 0 again at index 1700, sim time back to 0).
  terms.erase(terms.begin() + 500);  // index i >= 500 now holds cycle i + 1
  terms[899].qd()[2] = std::nan("");  // cycle 900
  const msg::ControlTerms repeat = terms[1299];
  terms.insert(terms.begin() + 1300, repeat);  // cycle 1300 twice
  const auto fresh = record(traj, 2000);
  for (std::size_t i = 1700; i < terms.size(); ++i) terms[i] = fresh[i - 1700];
  const IdDataset d = build_id_dataset(terms, every_cycle(w));
  ASSERT_GT(d.X.rows(), 0);
  // Every row's window k−w+1 … k+w must be contiguous in the input.
  std::vector<std::uint64_t> rows_before_restart;
  for (std::size_t r = 0; r < d.cycles.size(); ++r) {
    const std::uint64_t c = d.cycles[r];
    if (r > 0 && c < d.cycles[r - 1]) break;
    rows_before_restart.push_back(c);
  }
  auto has = [&](std::uint64_t c) {
    return std::find(rows_before_restart.begin(), rows_before_restart.end(), c) !=
           rows_before_restart.end();
  };
  // Row c's window is cycles c − w + 1 … c + w.
  // Missing cycle 500: rows 500 − w … 499 + w would need it.
  for (std::uint64_t c = 500 - w; c <= 499 + w; ++c) EXPECT_FALSE(has(c)) << c;
  EXPECT_TRUE(has(500 - w - 1));
  EXPECT_TRUE(has(500 + w));
  // NaN at cycle 900: no window may hold it.
  for (std::uint64_t c = 900 - w; c <= 899 + w; ++c) EXPECT_FALSE(has(c)) << c;
  EXPECT_TRUE(has(900 - w - 1));
  EXPECT_TRUE(has(900 + w));
  // Cycle 1300 twice: out go the windows that hold both copies (the step
  // 1300 → 1300), i.e. those reaching from 1299 or before to 1301 or after.
  for (std::uint64_t c = 1301 - w; c <= 1298 + w; ++c) EXPECT_FALSE(has(c)) << c;
  EXPECT_TRUE(has(1300 - w));
  EXPECT_TRUE(has(1299 + w));  // window 1300 (second copy) … 1319
  for (std::size_t r = 0; r < d.cycles.size(); ++r) {
    for (int j = 0; j < kIdInputs; ++j) ASSERT_TRUE(std::isfinite(d.X(static_cast<Eigen::Index>(r), j)));
  }
  // After the restart the rows start again at cycle w − 1.
  ASSERT_LT(rows_before_restart.size(), d.cycles.size());
  EXPECT_EQ(d.cycles[rows_before_restart.size()], static_cast<std::uint64_t>(w - 1));
  // Still right where the windows are whole (bias at w = 10: 9.8e-5 relative).
  EXPECT_LT(max_qdd_error(d, traj, kDt / 2), 1.2e-4 * traj.qdd_peak());
}

TEST(IdDataset, SubsamplesByCycleStrideThenEvenlyToMaxSamples) {
  const Sines traj;
  const auto terms = record(traj, 5000);
  IdDatasetOptions o;  // w = 40, stride 10, max 600
  const IdDataset a = build_id_dataset(terms, o);
  // Candidates: k in [39, 4959] with k % 10 == 0 -> 40 … 4950: 492 rows.
  ASSERT_EQ(a.cycles.size(), 492u);
  for (auto c : a.cycles) EXPECT_EQ(c % 10, 0u);
  EXPECT_EQ(a.cycles.front(), 40u);
  EXPECT_EQ(a.cycles.back(), 4950u);

  o.max_samples = 100;
  const IdDataset b = build_id_dataset(terms, o);
  ASSERT_EQ(b.cycles.size(), 100u);
  EXPECT_EQ(b.cycles.front(), 40u);
  for (std::size_t r = 1; r < b.cycles.size(); ++r) {
    const auto step = b.cycles[r] - b.cycles[r - 1];
    EXPECT_TRUE(step == 40u || step == 50u) << "row " << r << " step " << step;  // 492/100 → 4 or 5 strides
  }
  EXPECT_GT(b.cycles.back(), 4800u);  // spread over the whole recording

  // Deterministic: bitwise the same rows from the same terms.
  const IdDataset c = build_id_dataset(terms, o);
  EXPECT_EQ(b.cycles, c.cycles);
  EXPECT_TRUE(b.X == c.X);
  EXPECT_TRUE(b.Y == c.Y);
}

TEST(IdDataset, RejectsBadOptionsWrongJointCountAndTooShortRecordings) {
  const Sines traj;
  auto terms = record(traj, 200);
  auto expect_throw = [&](const IdDatasetOptions& o, const std::vector<msg::ControlTerms>& t,
                          const std::string& needle) {
    try {
      (void)build_id_dataset(t, o);
      ADD_FAILURE() << "no exception; expected one containing '" << needle << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  IdDatasetOptions o;
  o.half_window = 1;
  expect_throw(o, terms, "half_window must be >= 2");
  o = {};
  o.stride = 0;
  expect_throw(o, terms, "stride must be >= 1");
  o = {};
  o.max_samples = 0;
  expect_throw(o, terms, "max_samples must be >= 1");
  o = {};
  expect_throw(o, {}, "no sample qualifies: 0 terms");
  o.half_window = 150;
  expect_throw(o, terms, "longest run of contiguous finite cycles 200 (a row needs 2 half_window = 300)");
  o = {};
  o.stride = 1000;
  expect_throw(o, terms, "none with cycle % stride (1000) == 0");
  auto bad = terms;
  bad[17].n_joints(6);
  expect_throw({}, bad, "terms[17] (cycle 17) has n_joints = 6, expected 4");
}

// The pipeline: a contact-free recording whose command is the arm's rigid-
// body ID (what a perfect ID controller sends), with the sim's sensor noise
// → build_id_dataset → GpModel::train → the learned model predicts τ_ID at
// points of the trajectory it never saw, as skinwbc_id_model (model = gp)
// will query it (measured q, q̇ and the reference's q̈).
TEST(IdDatasetPipeline, GpLearnedFromTheDatasetPredictsInverseDynamicsOnTheTrajectory) {
  const sim::ArmRnea rnea(sim::icub_left_arm());
  const Sines traj;  // period 4 s
  const int cycles = 4000 + 2 * 40 + 1;
  const auto terms = record(traj, cycles, 2e-4, 5e-3, 3, &rnea);
  const IdDataset d = build_id_dataset(terms, {});  // default: w = 40, stride 10, max 600
  ASSERT_EQ(d.X.rows(), 401);
  gp::TrainOptions topt;
  topt.restarts = 1;
  topt.max_iterations = 100;
  gp::TrainReport report;
  const gp::GpModel model = gp::GpModel::train(d.X, d.Y, topt, &report);
  gp::GpWorkspace ws(model);

  // Held out: 397 states between the training cycles (t = (10 i + 5.3) ms),
  // noise-free, over the whole period.
  double sum2 = 0, ref2 = 0, worst = 0;
  std::array<double, kIdJoints> worst_j{};
  int count = 0;
  const test::AllocationGuard guard;  // the node's per-cycle path: predict() and the RNEA
  for (int i = 4; i < 401; ++i) {
    const double t = (10.0 * i + 5.3) * kDt;
    Joints q, qd, qdd;
    traj.eval(t, q, qd, qdd);
    double x[kIdInputs];
    for (int j = 0; j < kIdJoints; ++j) {
      x[j] = q[j];
      x[kIdJoints + j] = qd[j];
      x[2 * kIdJoints + j] = qdd[j];
    }
    double mean[kIdOutputs], truth[kIdOutputs];
    model.predict(x, mean, nullptr, ws);
    rnea.compute(q.data(), qd.data(), qdd.data(), truth);
    for (int j = 0; j < kIdJoints; ++j) {
      const double e = mean[j] - truth[j];
      sum2 += e * e;
      ref2 += truth[j] * truth[j];
      worst = std::max(worst, std::abs(e));
      worst_j[j] = std::max(worst_j[j], std::abs(e));
    }
    ++count;
  }
  const std::size_t allocations = guard.count();
  const double rms = std::sqrt(sum2 / (kIdJoints * count));
  const double ref_rms = std::sqrt(ref2 / (kIdJoints * count));
  std::printf("GP ID on %d held-out states: rms error %.4f N m, max %.4f N m (per joint %.4f %.4f "
              "%.4f %.4f); rms |tau_ID| %.3f N m; training %.2f s on %ld rows\n",
              count, rms, worst, worst_j[0], worst_j[1], worst_j[2], worst_j[3], ref_rms,
              report.seconds, static_cast<long>(d.X.rows()));
  EXPECT_EQ(allocations, 0u) << "allocations in " << count << " predictions";
  EXPECT_LT(rms, 0.01 * ref_rms);
  EXPECT_LT(worst, 0.02);  // N m, against torques of several N m
}

}  // namespace
}  // namespace skinwbc::id
