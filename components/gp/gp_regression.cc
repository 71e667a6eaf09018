#include "components/gp/gp_regression.h"

#include <Eigen/Cholesky>
#include <LBFGS.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace skinwbc::gp {
namespace {

constexpr double kLog2Pi = 1.8378770664093454836;
/// |log θ| beyond this (θ outside [6e-6, 1.6e5] in standardised units) is
/// treated as infeasible: the line search backs off instead of overflowing.
constexpr double kMaxAbsLogParam = 12.0;
/// Jitter ladder, relative to σ_f², tried when K is numerically not PD.
constexpr double kJitterFirst = 1e-10;
constexpr double kJitterFactor = 10.0;
constexpr int kJitterTries = 7;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Default start (standardised units): l = 1, σ_f = 1, σ_w = 0.1.
constexpr double kDefaultNoiseStd = 0.1;
// Ranges of the random starts (standardised units).
constexpr double kStartLengthLo = 0.2, kStartLengthHi = 5.0;
constexpr double kStartSignalLo = 0.5, kStartSignalHi = 2.0;
constexpr double kStartNoiseLo = 0.01, kStartNoiseHi = 0.5;

void check_finite(const Eigen::MatrixXd& m, const char* name, const char* where) {
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      if (!std::isfinite(m(r, c))) {
        std::ostringstream os;
        os << where << ": row " << r << ", column " << c << " of " << name << " is "
           << (std::isnan(m(r, c)) ? "NaN" : "Inf");
        throw std::invalid_argument(os.str());
      }
    }
  }
}

void check_training_data(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, const char* where) {
  std::ostringstream os;
  os << where << ": ";
  if (X.rows() != Y.rows()) {
    os << "X has " << X.rows() << " rows but Y has " << Y.rows() << " (expected equal)";
    throw std::invalid_argument(os.str());
  }
  if (X.rows() < 2) {
    os << "need at least 2 samples, got " << X.rows();
    throw std::invalid_argument(os.str());
  }
  if (X.cols() < 1 || Y.cols() < 1) {
    os << "X and Y need at least one column, got " << X.cols() << " and " << Y.cols();
    throw std::invalid_argument(os.str());
  }
  check_finite(X, "X", where);
  check_finite(Y, "Y", where);
}

/// Population (ddof = 0) mean and std per column; a constant column gets std 1.
void column_stats(const Eigen::MatrixXd& M, Eigen::VectorXd& mean, Eigen::VectorXd& std_dev) {
  const double n = static_cast<double>(M.rows());
  mean = M.colwise().mean().transpose();
  std_dev.resize(M.cols());
  for (Eigen::Index c = 0; c < M.cols(); ++c) {
    const double var = (M.col(c).array() - mean(c)).square().sum() / n;
    const double s = std::sqrt(var);
    std_dev(c) = (s > 1e-12 * std::max(1.0, std::abs(mean(c)))) ? s : 1.0;
  }
}

/// XsT(d, i) = (X(i, d) − mean_d) / std_d, D×n (column = sample).
Eigen::MatrixXd standardise_inputs(const Eigen::MatrixXd& X, const Eigen::VectorXd& mean,
                                   const Eigen::VectorXd& std_dev) {
  Eigen::MatrixXd xst(X.cols(), X.rows());
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    for (Eigen::Index d = 0; d < X.cols(); ++d) xst(d, i) = (X(i, d) - mean(d)) / std_dev(d);
  return xst;
}

/// Z(d, i) = XsT(d, i) · exp(−log l_d).
void scale_inputs(const Eigen::MatrixXd& xst, const Eigen::VectorXd& log_l, Eigen::MatrixXd& z,
                  Eigen::VectorXd& inv_l) {
  inv_l = (-log_l.array()).exp().matrix();
  z.resize(xst.rows(), xst.cols());
  for (Eigen::Index i = 0; i < xst.cols(); ++i)
    for (Eigen::Index d = 0; d < xst.rows(); ++d) z(d, i) = xst(d, i) * inv_l(d);
}

/// Lower triangle (incl. diagonal) of K, Calandra eq. (8), plus `diag_extra`
/// (noise variance + jitter) on the diagonal.
void fill_kernel(const Eigen::MatrixXd& z, double sf2, double diag_extra, Eigen::MatrixXd& K) {
  const Eigen::Index n = z.cols();
  K.resize(n, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    K(j, j) = sf2 + diag_extra;
    for (Eigen::Index i = j + 1; i < n; ++i)
      K(i, j) = sf2 * std::exp(-0.5 * (z.col(i) - z.col(j)).squaredNorm());
  }
}

/// Lower triangles up to this size are inverted / multiplied directly; larger
/// ones are split in halves so the work goes to Eigen's blocked triangular
/// products (the LAPACK dtrtri / dlauum recursions).
constexpr Eigen::Index kRecursionBase = 96;

/// In place: the lower triangle of T (lower-triangular, non-singular) becomes
/// that of T⁻¹; the strict upper triangle is neither read nor written. n³/3
/// flops:  [A 0; B C]⁻¹ = [A⁻¹ 0; −C⁻¹ B A⁻¹  C⁻¹].  `tmp` is scratch of at
/// least ⌈n/2⌉ × ⌊n/2⌋, reused across calls so the objective does not
/// allocate (and page-fault) matrices of n²/4 doubles per evaluation.
void invert_lower(Eigen::Ref<Eigen::MatrixXd> T, Eigen::MatrixXd& tmp) {
  const Eigen::Index n = T.rows();
  if (n <= kRecursionBase) {
    auto inv = tmp.topLeftCorner(n, n);
    inv.setIdentity();
    T.triangularView<Eigen::Lower>().solveInPlace(inv);
    T.triangularView<Eigen::Lower>() = inv;
    return;
  }
  const Eigen::Index m = n / 2;
  auto A = T.topLeftCorner(m, m);
  auto B = T.bottomLeftCorner(n - m, m);
  auto C = T.bottomRightCorner(n - m, n - m);
  C.triangularView<Eigen::Lower>().solveInPlace(B);  // B ← C⁻¹ B, C still the factor
  invert_lower(A, tmp);
  invert_lower(C, tmp);
  auto cba = tmp.topLeftCorner(n - m, m);
  cba.noalias() = B * A.triangularView<Eigen::Lower>();  // C⁻¹ B A⁻¹
  B = -cba;
}

/// In place: for lower-triangular X, the lower triangle of X becomes that of
/// the symmetric XᵀX; the strict upper triangle is neither read nor written.
/// n³/3 flops, with X = [P 0; Q R]:  XᵀX = [PᵀP + QᵀQ  QᵀR; RᵀQ  RᵀR].
/// `tmp` as for invert_lower().
void lower_gram_in_place(Eigen::Ref<Eigen::MatrixXd> X, Eigen::MatrixXd& tmp) {
  const Eigen::Index n = X.rows();
  if (n <= kRecursionBase) {
    auto g = tmp.topLeftCorner(n, n);
    g = X.triangularView<Eigen::Lower>();
    X.triangularView<Eigen::Lower>() =
        g.transpose() * g.triangularView<Eigen::Lower>();
    return;
  }
  const Eigen::Index m = n / 2;
  auto P = X.topLeftCorner(m, m);
  auto Q = X.bottomLeftCorner(n - m, m);
  auto R = X.bottomRightCorner(n - m, n - m);
  lower_gram_in_place(P, tmp);                                   // PᵀP
  P.selfadjointView<Eigen::Lower>().rankUpdate(Q.transpose());   // + QᵀQ, Q still original
  auto rq = tmp.topLeftCorner(n - m, m);
  rq.noalias() = R.triangularView<Eigen::Lower>().transpose() * Q;  // RᵀQ, R still original
  Q = rq;
  lower_gram_in_place(R, tmp);                                   // RᵀR
}

/// Scratch reused across objective evaluations of one training run.
struct LmlScratch {
  Eigen::MatrixXd z, K, W, tmp;
  Eigen::VectorXd inv_l, alpha;
  Eigen::LLT<Eigen::MatrixXd, Eigen::Lower> llt;
};

/// Factorise K + jitter·I with the jitter ladder. Returns the jitter used,
/// or a negative value if K stays not PD.
double factorise(const Eigen::MatrixXd& z, double sf2, double sn2, LmlScratch& s) {
  double jitter = 0.0;
  for (int attempt = 0; attempt <= kJitterTries; ++attempt) {
    if (attempt > 0) jitter = sf2 * kJitterFirst * std::pow(kJitterFactor, attempt - 1);
    fill_kernel(z, sf2, sn2 + jitter, s.K);
    s.llt.compute(s.K);
    if (s.llt.info() == Eigen::Success) return jitter;
  }
  return -1.0;
}

/// log p(y | X, θ) on XsT (D×n) as given; θ = [log l, log σ_f, log σ_w].
/// Rasmussen & Williams eq. (2.30) and (5.9); kernel Calandra eq. (8).
double lml_impl(const Eigen::MatrixXd& xst, const Eigen::VectorXd& y, const Eigen::VectorXd& theta,
                Eigen::VectorXd* grad, LmlScratch& s) {
  const Eigen::Index D = xst.rows();
  const Eigen::Index n = xst.cols();
  if (grad) grad->setZero(D + 2);
  const double sf2 = std::exp(2.0 * theta(D));
  const double sn2 = std::exp(2.0 * theta(D + 1));
  scale_inputs(xst, theta.head(D), s.z, s.inv_l);
  if (factorise(s.z, sf2, sn2, s) < 0.0) return -kInf;

  s.alpha = s.llt.solve(y);
  const Eigen::MatrixXd& L = s.llt.matrixLLT();
  double half_logdet = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) half_logdet += std::log(L(i, i));
  const double lml = -0.5 * y.dot(s.alpha) - half_logdet - 0.5 * static_cast<double>(n) * kLog2Pi;
  if (!grad) return lml;

  // W = ααᵀ − K⁻¹; ∂lml/∂θ_j = ½ tr(W ∂K/∂θ_j) (R&W eq. (5.9)). Only the
  // lower triangle of K⁻¹ is formed, as (L⁻¹)ᵀ L⁻¹ from the factor: n³
  // flops where solving K X = I costs 2n³, and the dominant cost at large n.
  s.W = L;
  const Eigen::Index base = std::min(n, kRecursionBase);
  s.tmp.resize(std::max(n - n / 2, base), std::max(n / 2, base));
  invert_lower(s.W, s.tmp);
  lower_gram_in_place(s.W, s.tmp);

  Eigen::VectorXd& g = *grad;
  for (Eigen::Index j = 0; j < n; ++j) {
    const double aj = s.alpha(j);
    // Diagonal: ∂K_jj/∂log σ_f = 2σ_f², ∂K_jj/∂log σ_w = 2σ_w², lengthscales 0.
    const double wjj = aj * aj - s.W(j, j);
    g(D) += wjj * sf2;
    g(D + 1) += wjj * sn2;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      // Off-diagonal pairs appear twice in the trace: ½·2 = 1.
      const double wk = (s.alpha(i) * aj - s.W(i, j)) * s.K(i, j);
      g(D) += 2.0 * wk;
      for (Eigen::Index d = 0; d < D; ++d) {
        const double diff = s.z(d, i) - s.z(d, j);
        g(d) += wk * diff * diff;  // ∂K/∂log l_d = K_f · (Δ_d / l_d)²
      }
    }
  }
  return lml;
}

Eigen::VectorXd pack(const SeArdHyper& h) {
  const Eigen::Index D = h.log_lengthscales.size();
  Eigen::VectorXd theta(D + 2);
  theta.head(D) = h.log_lengthscales;
  theta(D) = h.log_signal_std;
  theta(D + 1) = h.log_noise_std;
  return theta;
}

SeArdHyper unpack(const Eigen::VectorXd& theta) {
  const Eigen::Index D = theta.size() - 2;
  return SeArdHyper{theta.head(D), theta(D), theta(D + 1)};
}

/// Negative log marginal likelihood for LBFGSpp, with the noise floor and
/// the parameter box; remembers the best feasible point it has seen so a
/// line-search failure still yields a usable optimum.
class NegLml {
 public:
  NegLml(const Eigen::MatrixXd& xst, const Eigen::VectorXd& y, double min_log_noise)
      : xst_(xst), y_(y), min_log_noise_(min_log_noise) {}

  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd& grad) {
    ++evaluations_;
    const Eigen::Index D = xst_.rows();
    grad.setZero(x.size());
    if (!x.allFinite() || x.cwiseAbs().maxCoeff() > kMaxAbsLogParam) return kInf;
    theta_ = x;
    const bool clamped = theta_(D + 1) < min_log_noise_;
    if (clamped) theta_(D + 1) = min_log_noise_;
    const double lml = lml_impl(xst_, y_, theta_, &g_, scratch_);
    if (!std::isfinite(lml) || !g_.allFinite()) return kInf;
    grad = -g_;
    if (clamped) grad(D + 1) = 0.0;
    if (-lml < best_f_) {
      best_f_ = -lml;
      best_theta_ = theta_;
    }
    return -lml;
  }

  void reset() {
    best_f_ = kInf;
    evaluations_ = 0;
  }
  double best_f() const { return best_f_; }
  const Eigen::VectorXd& best_theta() const { return best_theta_; }
  int evaluations() const { return evaluations_; }

 private:
  const Eigen::MatrixXd& xst_;
  const Eigen::VectorXd& y_;
  double min_log_noise_;
  LmlScratch scratch_;
  Eigen::VectorXd theta_, g_, best_theta_;
  double best_f_ = kInf;
  int evaluations_ = 0;
};

struct FitResult {
  Eigen::VectorXd theta;
  OutputTrainReport report;
};

FitResult fit_output(const Eigen::MatrixXd& xst, const Eigen::VectorXd& ys,
                     const TrainOptions& opt, std::mt19937_64& rng) {
  const Eigen::Index D = xst.rows();
  const double min_log_noise = std::log(opt.min_noise_std);
  NegLml objective(xst, ys, min_log_noise);

  LBFGSpp::LBFGSParam<double> param;
  param.max_iterations = opt.max_iterations;
  param.epsilon = 1e-5;
  param.epsilon_rel = 1e-5;
  param.past = 3;
  param.delta = 1e-8;
  param.max_linesearch = 40;
  // Nocedal-Wright strong-Wolfe search: the plain backtracking search of
  // LBFGSpp 0.1.0 ran out of steps near every optimum on these objectives.
  param.linesearch = LBFGSpp::LBFGS_LINESEARCH_BACKTRACKING_STRONG_WOLFE;
  LBFGSpp::LBFGSSolver<double, LBFGSpp::LineSearchNocedalWright> solver(param);

  std::uniform_real_distribution<double> ul(std::log(kStartLengthLo), std::log(kStartLengthHi));
  std::uniform_real_distribution<double> us(std::log(kStartSignalLo), std::log(kStartSignalHi));
  std::uniform_real_distribution<double> un(std::log(std::max(kStartNoiseLo, opt.min_noise_std)),
                                            std::log(std::max(kStartNoiseHi, opt.min_noise_std)));

  FitResult best;
  double best_f = kInf;
  int failed = 0;
  for (int r = 0; r <= std::max(0, opt.restarts); ++r) {
    Eigen::VectorXd x(D + 2);
    if (r == 0) {
      x.head(D).setZero();
      x(D) = 0.0;
      x(D + 1) = std::log(std::max(kDefaultNoiseStd, opt.min_noise_std));
    } else {
      for (Eigen::Index d = 0; d < D; ++d) x(d) = ul(rng);
      x(D) = us(rng);
      x(D + 1) = un(rng);
    }
    objective.reset();
    double fx = kInf;
    int iterations = 0;
    bool ok = true;
    try {
      iterations = solver.minimize(objective, x, fx);
    } catch (const std::exception&) {
      ok = false;  // line search gave up: keep the best point seen
      ++failed;
    }
    if (objective.best_f() < best_f) {
      best_f = objective.best_f();
      best.theta = objective.best_theta();
      best.report.iterations = ok ? iterations : 0;
      best.report.evaluations = objective.evaluations();
      best.report.winning_restart = r;
    }
  }
  if (!std::isfinite(best_f)) {
    throw std::invalid_argument(
        "GpModel::train: no restart reached a positive-definite kernel matrix "
        "(check for duplicated inputs with conflicting targets or degenerate data)");
  }
  best.report.failed_restarts = failed;
  best.report.log_marginal_likelihood_standardised = -best_f;
  return best;
}

}  // namespace

double log_marginal_likelihood(const Eigen::MatrixXd& X, const Eigen::VectorXd& y,
                               const SeArdHyper& hyper, Eigen::VectorXd* grad) {
  const char* where = "log_marginal_likelihood";
  if (X.rows() != y.size()) {
    std::ostringstream os;
    os << where << ": X has " << X.rows() << " rows but y has " << y.size()
       << " entries (expected equal)";
    throw std::invalid_argument(os.str());
  }
  if (hyper.log_lengthscales.size() != X.cols()) {
    std::ostringstream os;
    os << where << ": " << hyper.log_lengthscales.size() << " lengthscales for " << X.cols()
       << " input columns (expected equal)";
    throw std::invalid_argument(os.str());
  }
  check_finite(X, "X", where);
  check_finite(y, "y", where);
  LmlScratch scratch;
  const Eigen::MatrixXd xst = X.transpose();
  const double lml = lml_impl(xst, y, pack(hyper), grad, scratch);
  if (!std::isfinite(lml) && grad) grad->setZero(X.cols() + 2);
  return lml;
}

namespace {
// Store the training inputs and both standardisations in `parts`; return the
// standardised inputs.
Eigen::MatrixXd standardise_training_data(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                                          GpModelParts& parts) {
  parts.x = X;
  column_stats(X, parts.x_mean, parts.x_std);
  column_stats(Y, parts.y_mean, parts.y_std);
  return standardise_inputs(X, parts.x_mean, parts.x_std);
}
}  // namespace

GpModel GpModel::train(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                       const TrainOptions& options, TrainReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  check_training_data(X, Y, "GpModel::train");
  if (!(options.min_noise_std > 0.0) || options.max_iterations < 1) {
    std::ostringstream os;
    os << "GpModel::train: need min_noise_std > 0 and max_iterations >= 1, got "
       << options.min_noise_std << " and " << options.max_iterations;
    throw std::invalid_argument(os.str());
  }
  GpModelParts parts;
  const Eigen::MatrixXd xst = standardise_training_data(X, Y, parts);
  const Eigen::Index n = X.rows();
  const Eigen::Index P = Y.cols();

  TrainReport local;
  parts.alpha.resize(n, P);
  for (Eigen::Index p = 0; p < P; ++p) {
    // Independent stream per output, so outputs do not depend on each other.
    std::mt19937_64 rng(options.seed + 0x9E3779B97F4A7C15ull * static_cast<std::uint64_t>(p));
    const Eigen::VectorXd ys = (Y.col(p).array() - parts.y_mean(p)) / parts.y_std(p);
    FitResult fit = fit_output(xst, ys, options, rng);
    fit.report.log_marginal_likelihood = fit.report.log_marginal_likelihood_standardised -
                                         static_cast<double>(n) * std::log(parts.y_std(p));
    const SeArdHyper h = unpack(fit.theta);

    // Final factorisation: α = K⁻¹ y (Calandra eq. (10)), jitter recorded.
    LmlScratch s;
    scale_inputs(xst, h.log_lengthscales, s.z, s.inv_l);
    const double jitter =
        factorise(s.z, std::exp(2.0 * h.log_signal_std), std::exp(2.0 * h.log_noise_std), s);
    if (jitter < 0.0) {
      std::ostringstream os;
      os << "GpModel::train: output " << p << ": kernel matrix not positive definite at the optimum";
      throw std::invalid_argument(os.str());
    }
    parts.alpha.col(p) = s.llt.solve(ys);
    parts.hyper.push_back(h);
    parts.jitter.push_back(jitter);
    local.outputs.push_back(fit.report);
  }
  GpModel model = from_parts(std::move(parts));
  local.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = std::move(local);
  return model;
}

GpModel GpModel::with_hyperparameters(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                                      const std::vector<SeArdHyper>& hyper) {
  const char* where = "GpModel::with_hyperparameters";
  check_training_data(X, Y, where);
  if (static_cast<Eigen::Index>(hyper.size()) != Y.cols()) {
    std::ostringstream os;
    os << where << ": " << hyper.size() << " hyperparameter sets for " << Y.cols()
       << " outputs (expected equal)";
    throw std::invalid_argument(os.str());
  }
  GpModelParts parts;
  const Eigen::MatrixXd xst = standardise_training_data(X, Y, parts);
  parts.alpha.resize(X.rows(), Y.cols());
  for (Eigen::Index p = 0; p < Y.cols(); ++p) {
    const SeArdHyper& h = hyper[static_cast<std::size_t>(p)];
    if (h.log_lengthscales.size() != X.cols()) {
      std::ostringstream os;
      os << where << ": output " << p << " has " << h.log_lengthscales.size()
         << " lengthscales, expected " << X.cols();
      throw std::invalid_argument(os.str());
    }
    const Eigen::VectorXd ys = (Y.col(p).array() - parts.y_mean(p)) / parts.y_std(p);
    LmlScratch s;
    scale_inputs(xst, h.log_lengthscales, s.z, s.inv_l);
    const double jitter =
        factorise(s.z, std::exp(2.0 * h.log_signal_std), std::exp(2.0 * h.log_noise_std), s);
    if (jitter < 0.0) {
      std::ostringstream os;
      os << where << ": output " << p << ": kernel matrix not positive definite";
      throw std::invalid_argument(os.str());
    }
    parts.alpha.col(p) = s.llt.solve(ys);
    parts.hyper.push_back(h);
    parts.jitter.push_back(jitter);
  }
  return from_parts(std::move(parts));
}

GpModel GpModel::from_parts(GpModelParts parts) {
  const char* where = "GpModel::from_parts";
  const Eigen::Index n = parts.x.rows();
  const Eigen::Index D = parts.x.cols();
  const Eigen::Index P = parts.y_mean.size();
  auto fail = [&](const std::string& what) {
    throw std::invalid_argument(std::string(where) + ": " + what);
  };
  auto expect = [&](const char* field, Eigen::Index got, Eigen::Index expected) {
    if (got != expected) {
      fail(std::string(field) + " has size " + std::to_string(got) + ", expected " +
           std::to_string(expected));
    }
  };
  if (n < 2 || D < 1 || P < 1) fail("need n >= 2 samples, D >= 1 inputs, P >= 1 outputs");
  expect("x_mean", parts.x_mean.size(), D);
  expect("x_std", parts.x_std.size(), D);
  expect("y_std", parts.y_std.size(), P);
  expect("hyper", static_cast<Eigen::Index>(parts.hyper.size()), P);
  expect("jitter", static_cast<Eigen::Index>(parts.jitter.size()), P);
  expect("alpha rows", parts.alpha.rows(), n);
  expect("alpha cols", parts.alpha.cols(), P);
  check_finite(parts.x, "x", where);
  check_finite(parts.x_mean, "x_mean", where);
  check_finite(parts.y_mean, "y_mean", where);
  check_finite(parts.alpha, "alpha", where);
  for (Eigen::Index d = 0; d < D; ++d)
    if (!(parts.x_std(d) > 0.0) || !std::isfinite(parts.x_std(d)))
      fail("x_std[" + std::to_string(d) + "] must be finite and > 0");
  for (Eigen::Index p = 0; p < P; ++p) {
    if (!(parts.y_std(p) > 0.0) || !std::isfinite(parts.y_std(p)))
      fail("y_std[" + std::to_string(p) + "] must be finite and > 0");
    const SeArdHyper& h = parts.hyper[static_cast<std::size_t>(p)];
    expect("log_lengthscales", h.log_lengthscales.size(), D);
    if (!h.log_lengthscales.allFinite() || !std::isfinite(h.log_signal_std) ||
        !std::isfinite(h.log_noise_std))
      fail("hyperparameters of output " + std::to_string(p) + " are not finite");
    const double j = parts.jitter[static_cast<std::size_t>(p)];
    if (!(j >= 0.0) || !std::isfinite(j))
      fail("jitter of output " + std::to_string(p) + " must be finite and >= 0");
  }

  GpModel m;
  const Eigen::MatrixXd xst = standardise_inputs(parts.x, parts.x_mean, parts.x_std);
  m.z_.resize(static_cast<std::size_t>(P));
  m.chol_.resize(static_cast<std::size_t>(P));
  m.inv_lengthscale_.resize(static_cast<std::size_t>(P));
  for (Eigen::Index p = 0; p < P; ++p) {
    const auto up = static_cast<std::size_t>(p);
    const SeArdHyper& h = parts.hyper[up];
    LmlScratch s;
    scale_inputs(xst, h.log_lengthscales, m.z_[up], m.inv_lengthscale_[up]);
    fill_kernel(m.z_[up], std::exp(2.0 * h.log_signal_std),
                std::exp(2.0 * h.log_noise_std) + parts.jitter[up], s.K);
    s.llt.compute(s.K);
    if (s.llt.info() != Eigen::Success)
      fail("kernel matrix of output " + std::to_string(p) + " is not positive definite");
    // Stored as Lᵀ (upper triangle, column-major), i.e. L by rows: predict()'s
    // solve with L then runs as dot products over contiguous rows, which
    // streams the n²/2 doubles of L faster than column sweeps once L no
    // longer fits in cache (the variance is memory bound at large n).
    m.chol_[up] = s.llt.matrixU();
  }
  m.parts_ = std::move(parts);
  return m;
}

const SeArdHyper& GpModel::hyper(int output) const {
  if (output < 0 || output >= output_dim()) {
    throw std::invalid_argument("GpModel::hyper: output " + std::to_string(output) +
                                " out of range [0, " + std::to_string(output_dim()) + ")");
  }
  return parts_.hyper[static_cast<std::size_t>(output)];
}

double GpModel::noise_std(int output) const {
  return std::exp(hyper(output).log_noise_std) * parts_.y_std(output);
}

double GpModel::signal_std(int output) const {
  return std::exp(hyper(output).log_signal_std) * parts_.y_std(output);
}

double GpModel::lengthscale(int output, int input) const {
  const SeArdHyper& h = hyper(output);
  if (input < 0 || input >= input_dim()) {
    throw std::invalid_argument("GpModel::lengthscale: input " + std::to_string(input) +
                                " out of range [0, " + std::to_string(input_dim()) + ")");
  }
  return std::exp(h.log_lengthscales(input)) * parts_.x_std(input);
}

void GpModel::predict(const double* x, double* mean, double* var, GpWorkspace& ws,
                      VarianceKind kind) const {
  const int n = size(), D = input_dim(), P = output_dim();
  if (ws.n_ != n || ws.d_ != D || ws.p_ != P) {
    throw std::invalid_argument("GpModel::predict: workspace built for a different model (n, D, P) = (" +
                                std::to_string(ws.n_) + ", " + std::to_string(ws.d_) + ", " +
                                std::to_string(ws.p_) + "), expected (" + std::to_string(n) +
                                ", " + std::to_string(D) + ", " + std::to_string(P) + ")");
  }
  for (int d = 0; d < D; ++d) {
    if (!std::isfinite(x[d]))
      throw std::invalid_argument("GpModel::predict: query input " + std::to_string(d) +
                                  " is not finite");
    ws.xs_(d) = (x[d] - parts_.x_mean(d)) / parts_.x_std(d);
  }
  for (int p = 0; p < P; ++p) {
    const auto up = static_cast<std::size_t>(p);
    const SeArdHyper& h = parts_.hyper[up];
    const Eigen::MatrixXd& z = z_[up];
    ws.z_ = ws.xs_.cwiseProduct(inv_lengthscale_[up]);
    const double sf2 = std::exp(2.0 * h.log_signal_std);
    for (int i = 0; i < n; ++i)
      ws.kstar_(i) = sf2 * std::exp(-0.5 * (z.col(i) - ws.z_).squaredNorm());
    const double ys = parts_.y_std(p);
    // μ = k*ᵀ K⁻¹ y = k*ᵀ α, Calandra eq. (10).
    mean[p] = ws.kstar_.dot(parts_.alpha.col(p)) * ys + parts_.y_mean(p);
    if (var) {
      // σ² = k** − k*ᵀ K⁻¹ k* = σ_f² − ‖L⁻¹ k*‖², Calandra eq. (10); chol_
      // holds Lᵀ (see from_parts), so its transpose is L, row-major.
      chol_[up].transpose().triangularView<Eigen::Lower>().solveInPlace(ws.kstar_);
      double v = std::max(0.0, sf2 - ws.kstar_.squaredNorm());
      if (kind == VarianceKind::kObservation) v += std::exp(2.0 * h.log_noise_std);
      var[p] = v * ys * ys;
    }
  }
}

void GpModel::predict(const Eigen::VectorXd& x, Eigen::VectorXd& mean, Eigen::VectorXd* var,
                      GpWorkspace& ws, VarianceKind kind) const {
  if (x.size() != input_dim() || mean.size() != output_dim() ||
      (var && var->size() != output_dim())) {
    throw std::invalid_argument(
        "GpModel::predict: query has " + std::to_string(x.size()) + " inputs (expected " +
        std::to_string(input_dim()) + "), mean has " + std::to_string(mean.size()) +
        (var ? ", var has " + std::to_string(var->size()) : std::string()) + " entries (expected " +
        std::to_string(output_dim()) + ")");
  }
  predict(x.data(), mean.data(), var ? var->data() : nullptr, ws, kind);
}

void GpModel::predict(const Eigen::MatrixXd& Xq, Eigen::MatrixXd* mean, Eigen::MatrixXd* var,
                      VarianceKind kind) const {
  if (Xq.cols() != input_dim()) {
    throw std::invalid_argument("GpModel::predict: query has " + std::to_string(Xq.cols()) +
                                " columns, expected " + std::to_string(input_dim()));
  }
  GpWorkspace ws(*this);
  Eigen::VectorXd x(input_dim()), mu(output_dim()), v(output_dim());
  if (mean) mean->resize(Xq.rows(), output_dim());
  if (var) var->resize(Xq.rows(), output_dim());
  for (Eigen::Index r = 0; r < Xq.rows(); ++r) {
    x = Xq.row(r).transpose();
    predict(x.data(), mu.data(), var ? v.data() : nullptr, ws, kind);
    if (mean) mean->row(r) = mu.transpose();
    if (var) var->row(r) = v.transpose();
  }
}

GpWorkspace::GpWorkspace(const GpModel& model)
    : n_(model.size()),
      d_(model.input_dim()),
      p_(model.output_dim()),
      xs_(model.input_dim()),
      z_(model.input_dim()),
      kstar_(model.size()) {}

}  // namespace skinwbc::gp
