/// @file
/// skinwbc_gp_bench: our side of the GP benchmark against scikit-learn
/// (tests/bench/gp_vs_sklearn.sh runs both on the same data and prints one
/// comparison table; tests/bench/gp_sklearn.py is the peer).
///
///     skinwbc_gp_bench --out DIR [--sizes 200,500,1000,2000,4000] [--test 1000]
///                      [--pool N] [--restarts 1] [--max-iterations 50]
///                      [--queries 1000] [--seed 7] [--noise 0.05] [--data-only]
///
/// Data: the contact-model regression of a contact expert (Calandra
/// sec. III-B, eq. (6)): inputs x = [q (4 joint angles, rad), F (3, N)],
/// output the shoulder-pitch torque a contact force F produces,
///
///     τ_0 = (J_c(q)ᵀ F)_0 + ε,     ε ~ N(0, noise²) N m,
///
/// where J_c is the station Jacobian of a fixed point on the forearm (12 cm
/// along its axis) of the project's Simbody arm (sim::ArmModel, iCub left
/// arm). q is uniform in the box the deploy graphs' reference sweeps
/// (q0 ± [0.35 0.35 0.45 0.45] rad), F uniform in [−8, 8]³ N (world
/// frame). One std::mt19937_64 seeded with --seed draws a pool of
/// max(--sizes, --pool) training rows, a second one --test held-out rows; the
/// training set of size n is the pool's first n rows, so the sets are nested
/// and the test set is the same whatever --sizes is. Both are written to DIR/train.csv
/// and DIR/test.csv (%.17g, header q0,q1,q2,q3,fx,fy,fz,tau0), which the
/// peer reads: both sides train on bit-identical data.
///
/// Per n, what is measured (single thread: Eigen without OpenMP), each time
/// as wall-clock and as this thread's CPU time (CLOCK_THREAD_CPUTIME_ID):
///   - train s: wall time of GpModel::train (TrainReport::seconds) with
///     --restarts random restarts besides the default start and at most
///     --max-iterations L-BFGS iterations per start;
///   - LML: log p(y | X, θ) of the standardised targets at the optimum,
///     TrainReport's log_marginal_likelihood_standardised (what
///     scikit-learn reports as log_marginal_likelihood_value_ with
///     normalize_y=True);
///   - single-query latency: the mean µs of GpModel::predict with a
///     GpWorkspace, one point at a time over the first --queries test rows,
///     mean only (Calandra eq. (10), μ = k*ᵀ α) and mean + variance
///     (eq. (10), σ² = k** − ‖L⁻¹ k*‖², plus σ_w² as scikit-learn returns
///     it with a WhiteKernel); 50 warm-up queries first;
///   - SMSE on the test set: mean squared error of the predictive mean
///     divided by the (population) variance of the test targets.
/// The fitted hyperparameters are also written in scikit-learn's
/// parametrisation (log of constant_value, length_scale_1..D in original
/// units, noise_level) so the peer can evaluate its own LML at our optimum:
/// a check that both LML figures are on one scale.
///
/// Output: a table on stdout and DIR/ours.csv (one row per n) and
/// DIR/ours_theta_<n>.csv. --data-only writes the data and stops.
///
/// Exit codes: 0 measured, 1 a failure (message on stderr), 2 bad options.

#include <CLI/CLI.hpp>
#include <Simbody.h>
#include <time.h>

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "components/gp/gp_regression.h"
#include "sim/arm_model.h"
#include "sim/arm_params.h"

namespace skinwbc::bench {
namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr int kInputs = 7;  // q0..q3, fx, fy, fz
constexpr int kJoints = sim::kArmDof;
constexpr int kOutputJoint = 0;  // shoulder pitch: every q and F component matters
constexpr double kContactPointAlongForearm = 0.12;  // m, z of DH frame 3 (capsule z ∈ [0, 0.19])
constexpr double kForceRange = 8.0;                 // N, |F_i| ≤ this
/// Half-widths of the q box: the deploy graphs' reference amplitudes, rad.
constexpr std::array<double, kJoints> kQAmplitude{0.35, 0.35, 0.45, 0.45};
constexpr int kWarmupQueries = 50;
/// The variance scikit-learn's predict(return_std=True) returns with a
/// WhiteKernel term: that of a new observation (same cost as the latent one).
constexpr gp::VarianceKind kKind = gp::VarianceKind::kObservation;

struct Config {
  std::string out_dir;
  std::vector<int> sizes{200, 500, 1000, 2000, 4000};
  int test = 1000;
  int pool = 0;  // training rows to write; 0: max(sizes)
  int restarts = 1;
  int max_iterations = 50;   // the value docs/PERFORMANCE.md explains
  int queries = 1000;
  std::uint64_t seed = 7;
  double noise = 0.05;
  bool data_only = false;
};

struct Dataset {
  RowMatrix x;        ///< rows × kInputs
  Eigen::VectorXd y;  ///< rows
};

/// τ_0 = (J_c(q)ᵀ F)_0 on the project's arm, plus noise: see the file comment.
class ContactTorque {
 public:
  ContactTorque() : arm_(sim::icub_left_arm()) {}

  void draw(std::mt19937_64& rng, double noise, int rows, Dataset& d) {
    const auto& p = arm_.params();
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    std::normal_distribution<double> eps(0.0, noise);
    d.x.resize(rows, kInputs);
    d.y.resize(rows);
    const sim::ArmModel::Vec zero{};
    SimTK::Vector tau;
    for (int r = 0; r < rows; ++r) {
      sim::ArmModel::Vec q{};
      for (int j = 0; j < kJoints; ++j) {
        const auto uj = static_cast<std::size_t>(j);
        q[uj] = std::clamp(p.q0[uj] + kQAmplitude[uj] * unit(rng), p.joints[uj].q_min,
                           p.joints[uj].q_max);
        d.x(r, j) = q[uj];
      }
      SimTK::Vec3 f;
      for (int i = 0; i < 3; ++i) {
        f[i] = kForceRange * unit(rng);
        d.x(r, kJoints + i) = f[i];
      }
      arm_.reset(q, zero);  // realizes the state: the Jacobian is at q
      arm_.matter().multiplyByStationJacobianTranspose(
          arm_.state(), arm_.forearm().getMobilizedBodyIndex(),
          SimTK::Vec3(0.0, 0.0, kContactPointAlongForearm), f, tau);
      d.y(r) = tau[kOutputJoint] + eps(rng);
    }
  }

 private:
  sim::ArmModel arm_;
};

void write_csv(const std::string& path, const Dataset& d) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) throw std::runtime_error("cannot write " + path);
  std::fprintf(f, "q0,q1,q2,q3,fx,fy,fz,tau0\n");
  for (Eigen::Index r = 0; r < d.x.rows(); ++r) {
    for (Eigen::Index c = 0; c < d.x.cols(); ++c) std::fprintf(f, "%.17g,", d.x(r, c));
    std::fprintf(f, "%.17g\n", d.y(r));
  }
  if (std::fclose(f) != 0) throw std::runtime_error("error writing " + path);
}

/// Wall-clock and CPU time of this thread: single-threaded work, so the two
/// agree on an idle machine; CPU time is what is left of the work's own cost
/// when other processes share the CPU.
struct Stopwatch {
  std::chrono::steady_clock::time_point wall0 = std::chrono::steady_clock::now();
  double cpu0 = thread_cpu_s();

  static double thread_cpu_s() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  }
  double wall_s() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  }
  double cpu_s() const { return thread_cpu_s() - cpu0; }
};

struct Latency {
  double wall_us = 0.0, cpu_us = 0.0;  ///< per query
};

struct Result {
  int n = 0;
  double train_s = 0.0, train_cpu_s = 0.0;
  double lml = 0.0;
  int iterations = 0, evaluations = 0, winning_restart = 0, failed_restarts = 0;
  Latency mean, mean_var;
  double smse = 0.0;
};

/// Mean µs per single-point predict() over the first `queries` test rows
/// (cycled if the test set is smaller); writes the predictive means of the
/// first test rows to `means` when given.
Latency time_queries(const gp::GpModel& model, const RowMatrix& xq, int queries, bool with_var,
                     Eigen::VectorXd* means) {
  gp::GpWorkspace ws(model);
  double mu = 0.0, var = 0.0, sink = 0.0;
  const auto rows = static_cast<int>(xq.rows());
  for (int i = 0; i < kWarmupQueries; ++i) {
    model.predict(xq.row(i % rows).data(), &mu, with_var ? &var : nullptr, ws, kKind);
    sink += mu + var;
  }
  const Stopwatch sw;
  for (int i = 0; i < queries; ++i) {
    model.predict(xq.row(i % rows).data(), &mu, with_var ? &var : nullptr, ws, kKind);
    sink += mu + var;
    if (means != nullptr && i < means->size()) (*means)(i) = mu;
  }
  const Latency l{1e6 * sw.wall_s() / queries, 1e6 * sw.cpu_s() / queries};
  if (!std::isfinite(sink)) throw std::runtime_error("non-finite prediction");
  return l;
}

Result run_one(const Config& cfg, const Dataset& pool, const Dataset& test, int n) {
  Result res;
  res.n = n;
  const Eigen::MatrixXd x = pool.x.topRows(n);
  const Eigen::MatrixXd y = pool.y.head(n);
  gp::TrainOptions opt;
  opt.restarts = cfg.restarts;
  opt.max_iterations = cfg.max_iterations;
  gp::TrainReport report;
  const Stopwatch sw;
  const gp::GpModel model = gp::GpModel::train(x, y, opt, &report);
  res.train_cpu_s = sw.cpu_s();
  const gp::OutputTrainReport& out = report.outputs.front();
  res.train_s = report.seconds;
  res.lml = out.log_marginal_likelihood_standardised;
  res.iterations = out.iterations;
  res.evaluations = out.evaluations;
  res.winning_restart = out.winning_restart;
  res.failed_restarts = out.failed_restarts;

  // SMSE on every test row; the latency loops run over the first `queries`.
  Eigen::VectorXd means(test.x.rows());
  time_queries(model, test.x, static_cast<int>(test.x.rows()), false, &means);
  const double var_y = (test.y.array() - test.y.mean()).square().mean();
  res.smse = (means - test.y).squaredNorm() / static_cast<double>(test.y.size()) / var_y;
  res.mean = time_queries(model, test.x, cfg.queries, false, nullptr);
  res.mean_var = time_queries(model, test.x, cfg.queries, true, nullptr);

  // Our optimum in scikit-learn's θ: log constant_value (σ_f², standardised
  // y), log length_scale (original x units), log noise_level (σ_w²).
  const std::string theta_path = cfg.out_dir + "/ours_theta_" + std::to_string(n) + ".csv";
  std::FILE* f = std::fopen(theta_path.c_str(), "w");
  if (f == nullptr) throw std::runtime_error("cannot write " + theta_path);
  const gp::SeArdHyper& h = model.hyper(0);
  std::fprintf(f, "%.17g", 2.0 * h.log_signal_std);
  for (int d = 0; d < kInputs; ++d) std::fprintf(f, ",%.17g", std::log(model.lengthscale(0, d)));
  std::fprintf(f, ",%.17g\n", 2.0 * h.log_noise_std);
  std::fclose(f);
  return res;
}

int run(const Config& cfg) {
  const int n_max = std::max(cfg.pool, *std::max_element(cfg.sizes.begin(), cfg.sizes.end()));
  // Two streams, so the test set does not depend on the largest n.
  std::mt19937_64 train_rng(cfg.seed), test_rng(cfg.seed ^ 0x7E57'0000'0000'7E57ull);
  ContactTorque gen;
  Dataset pool, test;
  gen.draw(train_rng, cfg.noise, n_max, pool);
  gen.draw(test_rng, cfg.noise, cfg.test, test);
  write_csv(cfg.out_dir + "/train.csv", pool);
  write_csv(cfg.out_dir + "/test.csv", test);
  std::printf("skinwbc_gp_bench: %d training rows (nested prefixes), %d test rows -> %s/{train,test}.csv\n",
              n_max, cfg.test, cfg.out_dir.c_str());
  if (cfg.data_only) return 0;
  std::printf("restarts %d, max L-BFGS iterations %d, %d timed single queries (+%d warm-up)\n",
              cfg.restarts, cfg.max_iterations, cfg.queries, kWarmupQueries);
  std::printf("%6s %15s %12s %6s %6s %4s %15s %17s %10s\n", "n", "train s (cpu)", "LML", "iter",
              "evals", "win", "mean us (cpu)", "mean+var us (cpu)", "SMSE");
  std::fflush(stdout);

  const std::string csv_path = cfg.out_dir + "/ours.csv";
  std::FILE* csv = std::fopen(csv_path.c_str(), "w");
  if (csv == nullptr) throw std::runtime_error("cannot write " + csv_path);
  std::fprintf(csv,
               "n,train_s,train_cpu_s,lml,iterations,evaluations,winning_start,failed_restarts,"
               "mean_us,mean_cpu_us,mean_var_us,mean_var_cpu_us,smse\n");
  for (const int n : cfg.sizes) {
    const Result r = run_one(cfg, pool, test, n);
    std::printf("%6d %7.3f (%5.3f) %12.4f %6d %6d %4d %6.2f (%6.2f) %8.2f (%6.2f) %10.5f\n", r.n,
                r.train_s, r.train_cpu_s, r.lml, r.iterations, r.evaluations, r.winning_restart,
                r.mean.wall_us, r.mean.cpu_us, r.mean_var.wall_us, r.mean_var.cpu_us, r.smse);
    std::fflush(stdout);
    std::fprintf(csv, "%d,%.6f,%.6f,%.10g,%d,%d,%d,%d,%.4f,%.4f,%.4f,%.4f,%.8g\n", r.n, r.train_s,
                 r.train_cpu_s, r.lml, r.iterations, r.evaluations, r.winning_restart,
                 r.failed_restarts, r.mean.wall_us, r.mean.cpu_us, r.mean_var.wall_us,
                 r.mean_var.cpu_us, r.smse);
    std::fflush(csv);
  }
  std::fclose(csv);
  return 0;
}

}  // namespace
}  // namespace skinwbc::bench

int main(int argc, char** argv) {
  using namespace skinwbc::bench;
  Config cfg;
  CLI::App app("skinwbc_gp_bench: train and time the project's GP on the contact-torque data "
               "that tests/bench/gp_sklearn.py also reads");
  app.add_option("--out", cfg.out_dir, "directory for the data and result CSV files")->required();
  app.add_option("--sizes", cfg.sizes, "training-set sizes")
      ->delimiter(',')
      ->check(CLI::Range(2, 100000))
      ->capture_default_str();
  app.add_option("--test", cfg.test, "held-out rows")->check(CLI::Range(1, 1000000))->capture_default_str();
  app.add_option("--pool", cfg.pool, "training rows to write (default: the largest size)")
      ->check(CLI::Range(0, 1000000));
  app.add_option("--restarts", cfg.restarts, "random restarts besides the default start")
      ->check(CLI::Range(0, 100))
      ->capture_default_str();
  app.add_option("--max-iterations", cfg.max_iterations, "L-BFGS iterations per start")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--queries", cfg.queries, "timed single-point predictions per figure")
      ->check(CLI::Range(1, 10000000))
      ->capture_default_str();
  app.add_option("--seed", cfg.seed, "seed of the data")->capture_default_str();
  app.add_option("--noise", cfg.noise, "std of the torque noise, N m")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  app.add_flag("--data-only", cfg.data_only, "write train.csv and test.csv, then stop");
  CLI11_PARSE(app, argc, argv);
  try {
    return run(cfg);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinwbc_gp_bench: %s\n", e.what());
    return 1;
  }
}
