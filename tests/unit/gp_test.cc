#include "components/gp/gp_model_file.h"
#include "components/gp/gp_regression.h"
#include "tests/support/alloc_counter.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace skinwbc::gp {
namespace {

Eigen::MatrixXd uniform(std::mt19937_64& rng, Eigen::Index rows, Eigen::Index cols, double lo,
                        double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index c = 0; c < cols; ++c)
    for (Eigen::Index r = 0; r < rows; ++r) m(r, c) = u(rng);
  return m;
}

Eigen::VectorXd sin_truth(const Eigen::MatrixXd& X) { return (3.0 * X.col(0).array()).sin(); }

struct Sin1d {
  Eigen::MatrixXd X, Y;
};

Sin1d make_sin1d(std::uint64_t seed, int n = 60, double noise = 0.05) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, noise);
  Sin1d d;
  d.X = uniform(rng, n, 1, -2.0, 2.0);
  d.Y = sin_truth(d.X);
  for (int i = 0; i < n; ++i) d.Y(i, 0) += g(rng);
  return d;
}

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "gp_test_" + name;
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string load_error(const std::string& path, int inputs = -1, int outputs = -1) {
  try {
    if (inputs < 0) {
      load_model(path);
    } else {
      load_model(path, inputs, outputs);
    }
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "<no exception>";
}

bool bit_equal(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// --- log marginal likelihood --------------------------------------------------

TEST(GpLml, GradientMatchesCentralFiniteDifferences) {
  std::mt19937_64 rng(7);
  const int n = 20, D = 3;
  const Eigen::MatrixXd X = uniform(rng, n, D, -1.5, 1.5);
  const Eigen::VectorXd y = (X.col(0).array() * 2.0).sin() + X.col(1).array().square() +
                            0.1 * uniform(rng, n, 1, -1.0, 1.0).col(0).array();
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    SeArdHyper h{Eigen::VectorXd(D), u(rng), -1.5 + 0.5 * u(rng)};
    for (int d = 0; d < D; ++d) h.log_lengthscales(d) = u(rng);
    Eigen::VectorXd g;
    const double f0 = log_marginal_likelihood(X, y, h, &g);
    ASSERT_TRUE(std::isfinite(f0));
    ASSERT_EQ(g.size(), D + 2);
    EXPECT_DOUBLE_EQ(log_marginal_likelihood(X, y, h, nullptr), f0);
    const double step = 1e-5;
    for (int j = 0; j < D + 2; ++j) {
      auto shifted = [&](double delta) {
        SeArdHyper s = h;
        if (j < D) s.log_lengthscales(j) += delta;
        if (j == D) s.log_signal_std += delta;
        if (j == D + 1) s.log_noise_std += delta;
        return log_marginal_likelihood(X, y, s, nullptr);
      };
      const double fd = (shifted(step) - shifted(-step)) / (2.0 * step);
      EXPECT_NEAR(g(j), fd, 1e-5 * std::max(1.0, std::abs(fd)))
          << "trial " << trial << ", parameter " << j;
    }
  }
}

TEST(GpLml, MatchesDenseFormula) {
  std::mt19937_64 rng(3);
  const Eigen::MatrixXd X = uniform(rng, 6, 2, -1.0, 1.0);
  const Eigen::VectorXd y = uniform(rng, 6, 1, -1.0, 1.0).col(0);
  const SeArdHyper h{Eigen::Vector2d(std::log(0.7), std::log(1.3)), std::log(1.2), std::log(0.3)};
  Eigen::MatrixXd K(6, 6);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) {
      const double r = std::pow((X(i, 0) - X(j, 0)) / 0.7, 2) + std::pow((X(i, 1) - X(j, 1)) / 1.3, 2);
      K(i, j) = 1.44 * std::exp(-0.5 * r) + (i == j ? 0.09 : 0.0);
    }
  const double expected = -0.5 * y.dot(K.inverse() * y) - 0.5 * std::log(K.determinant()) -
                          3.0 * std::log(2.0 * M_PI);
  EXPECT_NEAR(log_marginal_likelihood(X, y, h, nullptr), expected, 1e-10);
}

// --- closed form, Calandra eq. (10) -----------------------------------------

TEST(GpPredict, MatchesClosedFormOnTinyProblem) {
  Eigen::MatrixXd X(3, 1), Y(3, 1);
  X << -1.0, 0.5, 2.0;
  Y << 0.3, -0.4, 1.1;
  const double ell = 0.8, sf = 1.3, sw = 0.2;  // standardised units
  const SeArdHyper h{Eigen::VectorXd::Constant(1, std::log(ell)), std::log(sf), std::log(sw)};
  const GpModel model = GpModel::with_hyperparameters(X, Y, {h});

  // Independent computation: standardise by hand, invert K with Eigen.
  const double mx = X.mean(), sx = std::sqrt((X.array() - mx).square().mean());
  const double my = Y.mean(), sy = std::sqrt((Y.array() - my).square().mean());
  auto k = [&](double a, double b) {
    const double d = ((a - mx) / sx - (b - mx) / sx) / ell;
    return sf * sf * std::exp(-0.5 * d * d);
  };
  Eigen::Matrix3d K;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) K(i, j) = k(X(i), X(j)) + (i == j ? sw * sw : 0.0);
  const Eigen::Matrix3d Kinv = K.inverse();
  const Eigen::Vector3d ys = (Y.array() - my) / sy;

  GpWorkspace ws(model);
  for (double xq : {-2.0, -1.0, 0.0, 0.7, 3.5}) {
    Eigen::Vector3d ks(k(X(0), xq), k(X(1), xq), k(X(2), xq));
    const double mu = ks.dot(Kinv * ys) * sy + my;
    const double var = (sf * sf - ks.dot(Kinv * ks)) * sy * sy;
    double m = 0, v = 0, vo = 0;
    model.predict(&xq, &m, &v, ws);
    EXPECT_NEAR(m, mu, 1e-12) << "x* = " << xq;
    EXPECT_NEAR(v, var, 1e-12) << "x* = " << xq;
    model.predict(&xq, &m, &vo, ws, VarianceKind::kObservation);
    EXPECT_NEAR(vo, var + sw * sw * sy * sy, 1e-12) << "x* = " << xq;
  }
}

// --- training -------------------------------------------------------------

TEST(GpTrain, RecoversNoiseAndPredictsSine) {
  const Sin1d d = make_sin1d(11);
  TrainReport report;
  const GpModel model = GpModel::train(d.X, d.Y, TrainOptions{}, &report);
  ASSERT_EQ(report.outputs.size(), 1u);
  EXPECT_EQ(model.size(), 60);
  EXPECT_EQ(model.input_dim(), 1);
  EXPECT_EQ(model.output_dim(), 1);
  EXPECT_GT(model.noise_std(0), 0.025);
  EXPECT_LT(model.noise_std(0), 0.1);

  // The reported LML agrees with the free function on the standardised data.
  const Eigen::MatrixXd Xs = (d.X.array() - model.parts().x_mean(0)) / model.parts().x_std(0);
  const Eigen::VectorXd ys = (d.Y.col(0).array() - model.parts().y_mean(0)) / model.parts().y_std(0);
  const double lml_s = log_marginal_likelihood(Xs, ys, model.hyper(0), nullptr);
  EXPECT_NEAR(report.outputs[0].log_marginal_likelihood_standardised, lml_s, 1e-9);
  EXPECT_NEAR(report.outputs[0].log_marginal_likelihood,
              lml_s - 60.0 * std::log(model.parts().y_std(0)), 1e-9);

  // Held-out SMSE against noisy targets.
  const Sin1d test = make_sin1d(12, 200);
  Eigen::MatrixXd mean, var;
  model.predict(test.X, &mean, &var);
  const double mse = (mean - test.Y).squaredNorm() / 200.0;
  const double var_y = (test.Y.array() - test.Y.mean()).square().mean();
  EXPECT_LT(mse / var_y, 0.05);

  // Variance grows away from the data (inputs lie in [-2, 2]).
  GpWorkspace ws(model);
  double x_in = 0.0, x_out = 5.0, m = 0, v_in = 0, v_out = 0;
  model.predict(&x_in, &m, &v_in, ws);
  model.predict(&x_out, &m, &v_out, ws);
  EXPECT_GT(v_out, 20.0 * v_in);
  EXPECT_NEAR(v_out, std::pow(model.signal_std(0), 2), 1e-6 * v_out);
}

TEST(GpTrain, ArdIgnoresIrrelevantInputs) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 0.05);
  const int n = 80;
  const Eigen::MatrixXd X = uniform(rng, n, 3, -2.0, 2.0);
  Eigen::MatrixXd Y(n, 1);
  for (int i = 0; i < n; ++i) Y(i, 0) = std::sin(2.0 * X(i, 0)) + g(rng);
  const GpModel model = GpModel::train(X, Y, TrainOptions{});
  const double l0 = model.lengthscale(0, 0);
  EXPECT_GT(model.lengthscale(0, 1), 10.0 * l0);
  EXPECT_GT(model.lengthscale(0, 2), 10.0 * l0);
}

TEST(GpTrain, MultiOutputHasIndependentHyperparameters) {
  std::mt19937_64 rng(9);
  const int n = 60;
  const Eigen::MatrixXd X = uniform(rng, n, 2, -2.0, 2.0);
  Eigen::MatrixXd Y(n, 2);
  std::normal_distribution<double> g(0.0, 0.05);
  for (int i = 0; i < n; ++i) {
    Y(i, 0) = std::sin(2.0 * X(i, 0)) + g(rng);        // depends on x0
    Y(i, 1) = 10.0 * std::cos(X(i, 1)) + 5.0 + g(rng);  // depends on x1, other scale
  }
  const GpModel model = GpModel::train(X, Y, TrainOptions{});
  EXPECT_LT(model.lengthscale(0, 0), model.lengthscale(0, 1));
  EXPECT_LT(model.lengthscale(1, 1), model.lengthscale(1, 0));
  GpWorkspace ws(model);
  const double x[2] = {0.3, -0.7};
  double mean[2], var[2];
  model.predict(x, mean, var, ws);
  EXPECT_NEAR(mean[0], std::sin(0.6), 0.1);
  EXPECT_NEAR(mean[1], 10.0 * std::cos(-0.7) + 5.0, 0.2);
}

TEST(GpTrain, DeterministicForFixedSeed) {
  const Sin1d d = make_sin1d(21, 40);
  TrainOptions opt;
  opt.seed = 42;
  const GpModel a = GpModel::train(d.X, d.Y, opt);
  const GpModel b = GpModel::train(d.X, d.Y, opt);
  EXPECT_TRUE(bit_equal(a.hyper(0).log_noise_std, b.hyper(0).log_noise_std));
  EXPECT_TRUE(bit_equal(a.hyper(0).log_signal_std, b.hyper(0).log_signal_std));
  EXPECT_TRUE(bit_equal(a.hyper(0).log_lengthscales(0), b.hyper(0).log_lengthscales(0)));
  EXPECT_EQ(std::memcmp(a.parts().alpha.data(), b.parts().alpha.data(), 40 * sizeof(double)), 0);
}

// --- errors -----------------------------------------------------------------

std::string train_error(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y) {
  try {
    GpModel::train(X, Y);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "<no exception>";
}

TEST(GpErrors, BadTrainingDataIsNamed) {
  Eigen::MatrixXd X = Eigen::MatrixXd::Random(20, 4), Y = Eigen::MatrixXd::Random(20, 2);
  EXPECT_NE(train_error(X, Eigen::MatrixXd::Random(19, 2)).find("X has 20 rows but Y has 19"),
            std::string::npos);
  EXPECT_NE(train_error(X.topRows(1), Y.topRows(1)).find("at least 2 samples, got 1"),
            std::string::npos);
  X(17, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(train_error(X, Y).find("row 17, column 3 of X is NaN"), std::string::npos)
      << train_error(X, Y);
  X(17, 3) = 0.0;
  Y(2, 1) = std::numeric_limits<double>::infinity();
  EXPECT_NE(train_error(X, Y).find("row 2, column 1 of Y is Inf"), std::string::npos);
}

TEST(GpErrors, WrongQueryDimensionThrows) {
  const Sin1d d = make_sin1d(1, 10);
  const GpModel model = GpModel::with_hyperparameters(
      d.X, d.Y, {SeArdHyper{Eigen::VectorXd::Zero(1), 0.0, std::log(0.1)}});
  GpWorkspace ws(model);
  Eigen::VectorXd x(2), mean(1);
  EXPECT_THROW(model.predict(x, mean, nullptr, ws), std::invalid_argument);
  Eigen::MatrixXd batch_mean;
  EXPECT_THROW(model.predict(Eigen::MatrixXd(3, 2), &batch_mean, nullptr), std::invalid_argument);
}

// --- model file ---------------------------------------------------------------

class GpFile : public ::testing::Test {
 protected:
  void SetUp() override {
    std::mt19937_64 rng(4);
    const Eigen::MatrixXd X = uniform(rng, 30, 2, -1.0, 1.0);
    Eigen::MatrixXd Y(30, 2);
    Y.col(0) = (2.0 * X.col(0)).array().sin() + X.col(1).array();
    Y.col(1) = X.col(0).array() * X.col(1).array();
    TrainOptions opt;
    opt.restarts = 1;
    model_ = GpModel::train(X, Y, opt);
    path_ = temp_path("model.txt");
    save_model(model_, path_);
  }
  void TearDown() override { std::remove(path_.c_str()); }

  GpModel model_ = GpModel::with_hyperparameters(
      Eigen::MatrixXd::Identity(2, 1), Eigen::MatrixXd::Identity(2, 1),
      {SeArdHyper{Eigen::VectorXd::Zero(1), 0.0, 0.0}});
  std::string path_;
};

TEST_F(GpFile, RoundTripIsBitIdentical) {
  const GpModel loaded = load_model(path_, 2, 2);
  EXPECT_EQ(loaded.size(), 30);
  GpWorkspace ws_a(model_), ws_b(loaded);
  std::mt19937_64 rng(8);
  const Eigen::MatrixXd Q = uniform(rng, 50, 2, -1.5, 1.5);
  for (int i = 0; i < Q.rows(); ++i) {
    const Eigen::Vector2d q = Q.row(i).transpose();
    double ma[2], va[2], mb[2], vb[2];
    model_.predict(q.data(), ma, va, ws_a);
    loaded.predict(q.data(), mb, vb, ws_b);
    for (int p = 0; p < 2; ++p) {
      EXPECT_TRUE(bit_equal(ma[p], mb[p])) << "query " << i << " output " << p;
      EXPECT_TRUE(bit_equal(va[p], vb[p])) << "query " << i << " output " << p;
    }
  }
  // Saving the loaded model reproduces the file byte for byte.
  const std::string again = temp_path("model_again.txt");
  save_model(loaded, again);
  EXPECT_EQ(read_file(again), read_file(path_));
  std::remove(again.c_str());
}

TEST_F(GpFile, RejectsWrongVersion) {
  std::string text = read_file(path_);
  text.replace(0, text.find('\n'), "skinwbc-gp 2");
  write_file(path_, text);
  EXPECT_EQ(load_error(path_), "file " + path_ + ": version 2 not supported (expected 1)");
}

TEST_F(GpFile, RejectsWrongMagic) {
  std::string text = read_file(path_);
  text.replace(0, text.find('\n'), "something-else 1");
  write_file(path_, text);
  const std::string e = load_error(path_);
  EXPECT_NE(e.find(path_), std::string::npos) << e;
  EXPECT_NE(e.find("line 1"), std::string::npos) << e;
}

TEST_F(GpFile, RejectsWrongDimension) {
  EXPECT_EQ(load_error(path_, 8, 2), "file " + path_ + ": model has 2 inputs, expected 8");
  EXPECT_EQ(load_error(path_, 2, 4), "file " + path_ + ": model has 2 outputs, expected 4");
}

TEST_F(GpFile, RejectsTruncatedFile) {
  const std::string text = read_file(path_);
  write_file(path_, text.substr(0, text.size() / 2));
  const std::string e = load_error(path_);
  EXPECT_NE(e.find("file " + path_ + ", line "), std::string::npos) << e;
}

TEST_F(GpFile, RejectsCorruptNumberWithLine) {
  std::string text = read_file(path_);
  const auto pos = text.find("log_signal_std ");
  const auto eol = text.find('\n', pos);
  text.replace(pos, eol - pos, "log_signal_std abc");
  const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + pos, '\n'));
  write_file(path_, text);
  const std::string e = load_error(path_);
  EXPECT_NE(e.find("file " + path_ + ", line " + std::to_string(line) + ": 'abc' is not a finite number"),
            std::string::npos)
      << e;
}

TEST_F(GpFile, RejectsWrongCount) {
  std::string text = read_file(path_);
  const auto pos = text.find("samples 30");
  text.replace(pos, 10, "samples 31");
  write_file(path_, text);
  const std::string e = load_error(path_);
  EXPECT_NE(e.find("'alpha' has 30 values, expected 31"), std::string::npos) << e;
}

// --- real-time properties ---------------------------------------------------

TEST(GpRealTime, PredictDoesNotAllocate) {
  std::mt19937_64 rng(2);
  const Eigen::MatrixXd X = uniform(rng, 100, 8, -1.0, 1.0);
  const Eigen::MatrixXd Y = uniform(rng, 100, 4, -1.0, 1.0);
  std::vector<SeArdHyper> h(4, SeArdHyper{Eigen::VectorXd::Zero(8), 0.0, std::log(0.1)});
  const GpModel model = GpModel::with_hyperparameters(X, Y, h);
  GpWorkspace ws(model);
  Eigen::VectorXd x = Eigen::VectorXd::Constant(8, 0.2), mean(4), var(4);
  double mean_raw[4], var_raw[4];
  test::AllocationGuard guard;
  for (int i = 0; i < 10; ++i) {
    model.predict(x.data(), mean_raw, var_raw, ws);
    model.predict(x.data(), mean_raw, nullptr, ws, VarianceKind::kObservation);
    model.predict(x, mean, &var, ws);
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_TRUE(std::isfinite(mean_raw[0]));
}

}  // namespace
}  // namespace skinwbc::gp
