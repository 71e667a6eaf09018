/// @file
/// skinwbc_component_bench: the per-cycle compute of each component's
/// algorithm, with the project's plain-C++ libraries (no DDS, no process).
///
///     skinwbc_component_bench [Google Benchmark flags, e.g.
///                              --benchmark_repetitions=5 --benchmark_filter=Gp]
///
/// Inputs are recorded first, in-process: 10 s (10 000 cycles of 1 ms) of
/// the bottle scene of deploy/arm_pd_bottle.xml — sim::ArmHardware with the
/// 1 L water bottle, the forearm skin (sim::SkinModel, 384 taxels) and the
/// F/T sensor (sim::FtSensor), seeds as skinwbc_sim derives them from seed 1,
/// driven by the graph's periodic reference and its joint PD (Calandra
/// eq. (12) without τ_ID). Every benchmark then cycles through these inputs,
/// so each iteration sees a new, realistic sample (contact and no contact),
/// the way the component sees one sample per cycle.
///
/// One benchmark per component's per-cycle work (what its node calls between
/// taking its input and writing its output):
///   JointPd                 wbo: τ_PD = K_P (q_des − q) + K_D (q̇_des − q̇), 4 joints
///   SkinFilter              skin reader: one raw 384-taxel frame → activations
///   FtFilter                F/T reader: one raw wrench → tared, low-passed wrench
///   Gating/threshold        gating classifier, bottle-graph configuration:
///                           GatingFeatures (1 region) + ThresholdGating classify
///   Gating/svm              GatingFeatures (4 regions) + SvmGating classify; the
///                           SVM (libsvm C-SVC, RBF, defaults) is trained at start-up
///                           on the recorded features, label = the sim's contact truth
///   GpExpert/mean+var       GP contact expert: predict mean and variance,
///                           Calandra eqs. (9)-(10), n = 500, 7 inputs [q, F], 4 outputs
///   GpExpert/mean           the same, mean only (eq. (10)'s μ)
///   InverseDynamics         sim::ArmModel::inverse_dynamics(q, q̇, q̈_des) (Simbody)
///   ArmHardware/...         one sim cycle: read (noisy q, q̇, τ), the PD command,
///                           submit, step (1 ms of Simbody); "bottle" with the
///                           obstacle, "bottle+sensors" also the skin model update
///                           and the F/T read, as skinwbc_sim does with sensors on
///
/// The GP model is built with fixed hyperparameters (GpModel::
/// with_hyperparameters: l = 1, σ_f = 1, σ_w = 0.1 in standardised units) on
/// 500 recorded cycles, since predict()'s cost depends on n, D and P, not on
/// the hyperparameters' values; the queries are other recorded cycles.
/// Counters: "contact" is the fraction of iterations whose sample (or step)
/// had the forearm touching the bottle; "sv" the SVM's support vectors.

#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <vector>

#include "components/control/joint_pd.h"
#include "components/gating/gating.h"
#include "components/gp/gp_regression.h"
#include "components/sensors/ft_filter.h"
#include "components/sensors/skin_filter.h"
#include "components/trajectory/periodic_trajectory.h"
#include "sim/arm_hardware.h"
#include "sim/arm_model.h"
#include "sim/arm_params.h"
#include "sim/ft_sensor.h"
#include "sim/obstacle.h"
#include "sim/skin_model.h"

namespace skinwbc::bench {
namespace {

constexpr int kJoints = sim::kArmDof;
constexpr int kTaxels = sim::SkinModel::kNumTaxels;
constexpr double kDt = 0.001;
constexpr int kRecordedCycles = 10000;  // 10 s of sim time
constexpr int kActivationStride = 8;    // keep the activations of every 8th cycle
constexpr int kGpTrainingPoints = 500;
constexpr std::uint64_t kSeed = 1;      // the graph's seed; skinwbc_sim: skin +1, F/T +2

// deploy/arm_pd_bottle.xml
const std::vector<double> kKp{40, 40, 20, 20};
const std::vector<double> kKd{1.0, 1.0, 0.3, 0.4};

trajectory::PeriodicTrajectoryParams graph_reference() {
  trajectory::PeriodicTrajectoryParams p;
  p.center = {-0.5235988, 0.5235988, 0.0, 0.7853982};
  p.amplitude = {0.35, 0.35, 0.45, 0.45};
  p.frequency = {0.4, 0.3, 0.5, 0.4};
  p.phase = {0, 0, 0, 0};
  p.ramp_time = 1.0;
  return p;
}

/// One sim cycle as the graph runs it: read, PD on the reference, submit,
/// step, and optionally the sensors (skinwbc_sim's publish_sensors()).
class BottleScene {
 public:
  BottleScene(bool bottle, bool sensors)
      : hw_(sim::icub_left_arm(), hardware_config(),
            bottle ? std::vector<sim::ObstacleParams>{sim::water_bottle_1l()}
                   : std::vector<sim::ObstacleParams>{}),
        traj_(graph_reference()),
        pd_(kKp, kKd) {
    if (sensors) {
      sim::SkinConfig sc;
      sc.seed = kSeed + 1;
      skin_ = std::make_unique<sim::SkinModel>(sc);
      sim::FtSensorConfig fc = sim::icub_ft_sensor_config();
      fc.seed = kSeed + 2;
      ft_ = std::make_unique<sim::FtSensor>(hw_.scene(), fc);
    }
  }

  /// Returns true if the forearm touches the obstacle after the step.
  bool cycle() {
    hw_.read(reading_);
    traj_.sample(hw_.time(), q_des_.data(), qd_des_.data(), qdd_des_.data());
    pd_.compute(q_des_.data(), qd_des_.data(), reading_.q.data(), reading_.qd.data(), tau_.data());
    hw_.submit(tau_.data(), kJoints);
    hw_.step();
    const bool touching = hw_.scene().num_obstacles() > 0 && hw_.scene().contact(0).in_contact;
    if (skin_) {
      contact_ = hw_.scene().contact(0);
      skin_->update(kDt, &contact_, 1, taxels_);
      wrench_ = ft_->read();
    }
    return touching;
  }

  const sim::SensorReading& reading() const { return reading_; }
  const std::array<double, kJoints>& q_des() const { return q_des_; }
  const std::array<double, kJoints>& qd_des() const { return qd_des_; }
  const std::array<double, kJoints>& qdd_des() const { return qdd_des_; }
  const std::uint8_t* taxels() const { return taxels_; }
  const sim::Wrench& wrench() const { return wrench_; }

 private:
  static sim::HardwareConfig hardware_config() {
    sim::HardwareConfig hc;
    hc.dt = kDt;
    hc.seed = kSeed;
    return hc;
  }

  sim::ArmHardware hw_;
  trajectory::PeriodicTrajectory traj_;
  control::JointPd pd_;
  std::unique_ptr<sim::SkinModel> skin_;
  std::unique_ptr<sim::FtSensor> ft_;
  sim::SensorReading reading_{};
  sim::ContactInfo contact_{};
  std::array<double, kJoints> q_des_{}, qd_des_{}, qdd_des_{}, tau_{};
  std::uint8_t taxels_[kTaxels] = {};
  sim::Wrench wrench_{};
};

/// What the components receive, cycle by cycle, from the recorded scene.
struct Recording {
  // Per cycle (kRecordedCycles): the state, the reference and the raw sensors.
  std::vector<std::array<double, kJoints>> q, qd, tau, q_des, qd_des, qdd_des;
  std::vector<std::uint8_t> raw_skin;       // cycles × kTaxels
  std::vector<sensors::Wrench> raw_wrench;
  std::vector<std::uint8_t> contact;        // the sim's truth after the step
  // Every kActivationStride-th cycle: what the readers output.
  std::vector<double> activations;          // samples × kTaxels
  std::vector<sensors::Wrench> wrench;      // filtered
  std::vector<std::uint8_t> sample_contact;
  double contact_fraction = 0.0;

  std::size_t samples() const { return sample_contact.size(); }
  const double* activation(std::size_t i) const { return activations.data() + i * kTaxels; }
};

Recording record() {
  Recording r;
  BottleScene scene(true, true);
  sensors::SkinFilter skin(kTaxels, sensors::SkinFilterParams{});
  sensors::FtFilterParams fp;
  fp.cutoff_hz = 30.0;  // the bottle graph's ft_reader
  sensors::FtFilter ft(fp);
  int touching = 0;
  for (int c = 0; c < kRecordedCycles; ++c) {
    const bool contact = scene.cycle();
    touching += contact ? 1 : 0;
    const auto& rd = scene.reading();
    r.q.push_back(rd.q);
    r.qd.push_back(rd.qd);
    r.tau.push_back(rd.tau);
    r.q_des.push_back(scene.q_des());
    r.qd_des.push_back(scene.qd_des());
    r.qdd_des.push_back(scene.qdd_des());
    r.raw_skin.insert(r.raw_skin.end(), scene.taxels(), scene.taxels() + kTaxels);
    sensors::Wrench w{};
    std::copy(scene.wrench().begin(), scene.wrench().end(), w.begin());
    r.raw_wrench.push_back(w);
    r.contact.push_back(contact ? 1 : 0);
    skin.update(scene.taxels(), kTaxels, kDt);
    ft.update(w);
    if (c % kActivationStride == 0) {
      r.activations.insert(r.activations.end(), skin.activations().begin(), skin.activations().end());
      r.wrench.push_back(ft.wrench());
      r.sample_contact.push_back(contact ? 1 : 0);
    }
  }
  r.contact_fraction = static_cast<double>(touching) / kRecordedCycles;
  return r;
}

const Recording& rec() {
  static const Recording r = record();
  return r;
}

void set_contact_counter(benchmark::State& st, std::int64_t touching) {
  st.counters["contact"] = benchmark::Counter(
      static_cast<double>(touching) / static_cast<double>(std::max<std::int64_t>(1, st.iterations())));
}

// --- components --------------------------------------------------------------

void BM_JointPd(benchmark::State& st) {
  const Recording& r = rec();
  const control::JointPd pd(kKp, kKd);
  std::array<double, kJoints> tau{};
  std::size_t i = 0;
  for (auto _ : st) {
    pd.compute(r.q_des[i].data(), r.qd_des[i].data(), r.q[i].data(), r.qd[i].data(), tau.data());
    benchmark::DoNotOptimize(tau.data());
    benchmark::ClobberMemory();
    if (++i == r.q.size()) i = 0;
  }
}

void BM_SkinFilter(benchmark::State& st) {
  const Recording& r = rec();
  sensors::SkinFilter f(kTaxels, sensors::SkinFilterParams{});
  std::size_t i = 0;
  while (!f.calibrated()) f.update(r.raw_skin.data() + (i++) * kTaxels, kTaxels, kDt);
  std::int64_t touching = 0;
  for (auto _ : st) {
    const sensors::SkinVerdict v = f.update(r.raw_skin.data() + i * kTaxels, kTaxels, kDt);
    benchmark::DoNotOptimize(v);
    touching += r.contact[i];
    if (++i == r.contact.size()) i = 0;
  }
  set_contact_counter(st, touching);
}

void BM_FtFilter(benchmark::State& st) {
  const Recording& r = rec();
  sensors::FtFilterParams fp;
  fp.cutoff_hz = 30.0;
  sensors::FtFilter f(fp);
  std::size_t i = 0;
  while (!f.tared()) f.update(r.raw_wrench[i++]);
  for (auto _ : st) {
    const sensors::FtVerdict v = f.update(r.raw_wrench[i]);
    benchmark::DoNotOptimize(v);
    benchmark::DoNotOptimize(f.wrench().data());
    if (++i == r.raw_wrench.size()) i = 0;
  }
}

gating::GatingFeaturesConfig features_config(int regions) {
  gating::GatingFeaturesConfig fc;
  fc.num_regions = regions;
  fc.region_of_taxel.resize(kTaxels);
  for (int t = 0; t < kTaxels; ++t) fc.region_of_taxel[static_cast<std::size_t>(t)] = t * regions / kTaxels;
  return fc;
}

void BM_GatingThreshold(benchmark::State& st) {
  const Recording& r = rec();
  gating::GatingFeatures features(features_config(1));
  gating::ThresholdGatingConfig tc;  // deploy/arm_pd_bottle.xml's gating
  tc.num_features = features.size();
  gating::ExpertThreshold e;
  e.feature_indices = {features.sum_index(0)};
  e.on_threshold = 1.0;
  e.off_threshold = 0.5;
  e.min_on_frames = 20;
  e.min_off_frames = 50;
  tc.experts.push_back(e);
  gating::ThresholdGating gate(tc);
  std::size_t i = 0;
  std::int64_t touching = 0;
  for (auto _ : st) {
    const sensors::Wrench& w = r.wrench[i];
    const double* x = features.compute(r.activation(i), kTaxels, w.data(), w.data() + 3);
    const std::uint32_t mask = gate.classify(x, features.size());
    benchmark::DoNotOptimize(mask);
    touching += r.sample_contact[i];
    if (++i == r.samples()) i = 0;
  }
  set_contact_counter(st, touching);
}

void BM_GatingSvm(benchmark::State& st) {
  const Recording& r = rec();
  gating::GatingFeatures features(features_config(4));
  Eigen::MatrixXd x(static_cast<Eigen::Index>(r.samples()), static_cast<Eigen::Index>(features.size()));
  std::vector<int> labels;
  for (std::size_t i = 0; i < r.samples(); ++i) {
    const sensors::Wrench& w = r.wrench[i];
    const double* f = features.compute(r.activation(i), kTaxels, w.data(), w.data() + 3);
    for (std::size_t k = 0; k < features.size(); ++k)
      x(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) = f[k];
    labels.push_back(r.sample_contact[i] ? 0 : gating::kNoContactLabel);
  }
  gating::SvmGating svm = gating::SvmGating::train(x, labels);
  std::size_t i = 0;
  std::int64_t touching = 0;
  for (auto _ : st) {
    const sensors::Wrench& w = r.wrench[i];
    const double* f = features.compute(r.activation(i), kTaxels, w.data(), w.data() + 3);
    const std::uint32_t mask = svm.classify(f, features.size());
    benchmark::DoNotOptimize(mask);
    touching += r.sample_contact[i];
    if (++i == r.samples()) i = 0;
  }
  set_contact_counter(st, touching);
  st.counters["sv"] = benchmark::Counter(static_cast<double>(svm.num_support_vectors()));
}

/// Inputs [q, F] of recorded sample i (the GP expert's q_force input).
void gp_input(const Recording& r, std::size_t i, double* x) {
  const std::size_t c = i * kActivationStride;  // the cycle of sample i
  for (int j = 0; j < kJoints; ++j) x[j] = r.q[c][static_cast<std::size_t>(j)];
  for (int k = 0; k < 3; ++k) x[kJoints + k] = r.wrench[i][static_cast<std::size_t>(k)];
}

void BM_GpExpert(benchmark::State& st, bool with_variance) {
  const Recording& r = rec();
  constexpr int kInputs = kJoints + 3;
  // Training points: every other sample; queries: the others.
  Eigen::MatrixXd X(kGpTrainingPoints, kInputs), Y(kGpTrainingPoints, kJoints);
  double x[kInputs];
  for (int p = 0; p < kGpTrainingPoints; ++p) {
    const auto i = static_cast<std::size_t>(2 * p) % r.samples();
    gp_input(r, i, x);
    for (int d = 0; d < kInputs; ++d) X(p, d) = x[d];
    for (int j = 0; j < kJoints; ++j) Y(p, j) = r.tau[i * kActivationStride][static_cast<std::size_t>(j)];
  }
  const gp::SeArdHyper h{Eigen::VectorXd::Zero(kInputs), 0.0, std::log(0.1)};
  const gp::GpModel model =
      gp::GpModel::with_hyperparameters(X, Y, std::vector<gp::SeArdHyper>(kJoints, h));
  gp::GpWorkspace ws(model);
  std::vector<std::array<double, kInputs>> queries(r.samples() / 2);
  for (std::size_t q = 0; q < queries.size(); ++q) gp_input(r, 2 * q + 1, queries[q].data());
  double mean[kJoints], var[kJoints];
  std::size_t i = 0;
  for (auto _ : st) {
    model.predict(queries[i].data(), mean, with_variance ? var : nullptr, ws);  // eqs. (9)-(10)
    benchmark::DoNotOptimize(mean);
    benchmark::DoNotOptimize(var);
    if (++i == queries.size()) i = 0;
  }
  st.counters["n"] = benchmark::Counter(model.size());
}

void BM_InverseDynamics(benchmark::State& st) {
  const Recording& r = rec();
  const sim::ArmModel arm(sim::icub_left_arm());
  std::size_t i = 0;
  for (auto _ : st) {
    const sim::ArmModel::Vec tau = arm.inverse_dynamics(r.q[i], r.qd[i], r.qdd_des[i]);
    benchmark::DoNotOptimize(tau);
    if (++i == r.q.size()) i = 0;
  }
}

void BM_ArmHardware(benchmark::State& st, bool bottle, bool sensors) {
  BottleScene scene(bottle, sensors);
  std::int64_t touching = 0;
  for (auto _ : st) touching += scene.cycle() ? 1 : 0;
  set_contact_counter(st, touching);
}

}  // namespace
}  // namespace skinwbc::bench

int main(int argc, char** argv) {
  using namespace skinwbc::bench;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  const Recording& r = rec();
  std::printf("recorded %d cycles of the bottle scene: forearm in contact in %.1f %% of them\n",
              kRecordedCycles, 100.0 * r.contact_fraction);
  const auto us = benchmark::kMicrosecond;
  benchmark::RegisterBenchmark("JointPd", BM_JointPd)->Unit(us);
  benchmark::RegisterBenchmark("SkinFilter", BM_SkinFilter)->Unit(us);
  benchmark::RegisterBenchmark("FtFilter", BM_FtFilter)->Unit(us);
  benchmark::RegisterBenchmark("Gating/threshold", BM_GatingThreshold)->Unit(us);
  benchmark::RegisterBenchmark("Gating/svm", BM_GatingSvm)->Unit(us);
  benchmark::RegisterBenchmark("GpExpert/mean+var", BM_GpExpert, true)->Unit(us);
  benchmark::RegisterBenchmark("GpExpert/mean", BM_GpExpert, false)->Unit(us);
  benchmark::RegisterBenchmark("InverseDynamics", BM_InverseDynamics)->Unit(us);
  benchmark::RegisterBenchmark("ArmHardware/no_obstacle", BM_ArmHardware, false, false)->Unit(us);
  benchmark::RegisterBenchmark("ArmHardware/bottle", BM_ArmHardware, true, false)->Unit(us);
  benchmark::RegisterBenchmark("ArmHardware/bottle+sensors", BM_ArmHardware, true, true)->Unit(us);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
