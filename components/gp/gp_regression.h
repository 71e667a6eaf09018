#pragma once
/// @file
/// Exact Gaussian-process regression with a squared-exponential ARD kernel,
/// the expert model of Calandra et al. (contact models τ_CM), section III-B.
///
///   k(x_p, x_q) = σ_f² exp(−½ (x_p − x_q)ᵀ Λ⁻¹ (x_p − x_q)) + σ_w² δ_pq     Calandra eq. (8)
///   Λ = diag(l_1², …, l_D²),  θ = [l_i, σ_f, σ_w]
///   p(y | D, x*) = N(μ(x*), σ²(x*))                                       Calandra eq. (9)
///   μ = k*ᵀ K⁻¹ y,   σ² = k** − k*ᵀ K⁻¹ k*                                 Calandra eq. (10)
///
/// Multi-output: one independent GP per output column of Y, all sharing the
/// training inputs, each with its own hyperparameters (e.g. the torques of 4
/// joints are 4 outputs).
///
/// Model / workspace split (Pinocchio style):
///   - GpModel is immutable after train() / from_parts(). It holds the input
///     and output standardisation, the hyperparameters, α = K⁻¹ y and the
///     Cholesky factor L (K = L Lᵀ) of each output.
///   - GpWorkspace holds the preallocated k*, v = L⁻¹ k* and scaled query
///     vectors; predict() with a workspace never allocates.
///
/// Inputs of predict():  x* (D values, original units).
/// Outputs of predict(): mean (P values, original units) and optionally the
///   variance (P values, original units², i.e. scaled by std_y²). By default
///   the variance is that of the latent f (eq. (10) with k** = σ_f²);
///   VarianceKind::kObservation adds the noise variance σ_w² (variance of a
///   new noisy measurement y*).
///
/// Standardisation: every input column is shifted by its mean and divided by
/// its population std (ddof = 0; a constant column gets std 1); every output
/// likewise. Hyperparameters (SeArdHyper) live in these standardised units.
/// The prior mean is therefore the training mean of each output; to use
/// Calandra's prior m_f ≡ τ_ID, train on τ − τ_ID and add τ_ID back.
///
/// Training maximises log p(y | X, θ) (Calandra sec. III-B, Rasmussen &
/// Williams eq. (2.30)) with L-BFGS in log-parameters from several seeded
/// starting points. Errors (bad shapes, NaN/Inf, wrong query size) throw
/// std::invalid_argument naming the problem.

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace skinwbc::gp {

/// SE-ARD hyperparameters of one output, in log space, standardised units.
struct SeArdHyper {
  Eigen::VectorXd log_lengthscales;  ///< log l_i, size D
  double log_signal_std = 0.0;       ///< log σ_f
  double log_noise_std = 0.0;        ///< log σ_w
};

struct TrainOptions {
  int restarts = 3;             ///< random restarts in addition to the default start
  int max_iterations = 200;     ///< L-BFGS iterations per restart
  std::uint64_t seed = 1;       ///< seeds std::mt19937_64 for the random starts
  double min_noise_std = 1e-4;  ///< lower bound on σ_w (standardised units)
};

struct OutputTrainReport {
  /// log p(y | X, θ) of the raw targets (original units: includes the
  /// −n log std_y Jacobian of the output standardisation).
  double log_marginal_likelihood = 0.0;
  /// Same, of the standardised targets (what scikit-learn reports as
  /// log_marginal_likelihood_value_ with normalize_y=True).
  double log_marginal_likelihood_standardised = 0.0;
  int iterations = 0;      ///< L-BFGS iterations of the winning restart (0 if it failed early)
  int evaluations = 0;     ///< objective evaluations of the winning restart
  int winning_restart = 0; ///< 0 = default start, 1.. = random starts
  int failed_restarts = 0; ///< restarts whose L-BFGS threw (e.g. line search gave up); best point seen is kept
};

struct TrainReport {
  std::vector<OutputTrainReport> outputs;  ///< one per output column
  double seconds = 0.0;                    ///< wall time of train()
};

enum class VarianceKind {
  kLatent,       ///< variance of f(x*), Calandra eq. (10)
  kObservation,  ///< variance of y* = f(x*) + ε, eq. (10) + σ_w²
};

/// Everything needed to rebuild a model without retraining (used by the
/// model file). Hyperparameters in standardised units.
struct GpModelParts {
  Eigen::MatrixXd x;        ///< n×D training inputs, original units
  Eigen::VectorXd x_mean;   ///< D
  Eigen::VectorXd x_std;    ///< D, > 0
  Eigen::VectorXd y_mean;   ///< P
  Eigen::VectorXd y_std;    ///< P, > 0
  std::vector<SeArdHyper> hyper;  ///< P
  std::vector<double> jitter;     ///< P, diagonal jitter added to K (usually 0)
  Eigen::MatrixXd alpha;          ///< n×P, α = K⁻¹ y_standardised per output
};

class GpWorkspace;

class GpModel {
 public:
  /// Standardise X (n×D) and Y (n×P), fit hyperparameters of each output by
  /// maximising the log marginal likelihood, precompute α and L.
  static GpModel train(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                       const TrainOptions& options = {}, TrainReport* report = nullptr);

  /// Standardise and factorise with given hyperparameters (standardised
  /// units, one per output) — no optimisation.
  static GpModel with_hyperparameters(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                                      const std::vector<SeArdHyper>& hyper);

  /// Rebuild from stored parts (validates sizes and values; recomputes L).
  static GpModel from_parts(GpModelParts parts);

  int input_dim() const { return static_cast<int>(parts_.x.cols()); }
  int output_dim() const { return static_cast<int>(parts_.y_mean.size()); }
  int size() const { return static_cast<int>(parts_.x.rows()); }
  const GpModelParts& parts() const { return parts_; }
  const SeArdHyper& hyper(int output) const;

  /// Hyperparameters converted to original units.
  double noise_std(int output) const;       ///< σ_w · std_y
  double signal_std(int output) const;      ///< σ_f · std_y
  double lengthscale(int output, int input) const;  ///< l_i · std_x_i

  /// Predictive mean and (optionally) variance at one query, Calandra
  /// eqs. (9)-(10). x: input_dim() values; mean, var: output_dim() values
  /// (var may be nullptr). Allocates nothing. Throws std::invalid_argument
  /// if ws was built for a model of different size.
  void predict(const double* x, double* mean, double* var, GpWorkspace& ws,
               VarianceKind kind = VarianceKind::kLatent) const;

  /// Same with size checks: throws std::invalid_argument if x.size() !=
  /// input_dim() or mean / *var are not output_dim() long. Allocates nothing.
  void predict(const Eigen::VectorXd& x, Eigen::VectorXd& mean, Eigen::VectorXd* var,
               GpWorkspace& ws, VarianceKind kind = VarianceKind::kLatent) const;

  /// Convenience batch version (allocates): Xq is m×D, results m×P.
  void predict(const Eigen::MatrixXd& Xq, Eigen::MatrixXd* mean, Eigen::MatrixXd* var,
               VarianceKind kind = VarianceKind::kLatent) const;

 private:
  friend class GpWorkspace;
  GpModel() = default;

  GpModelParts parts_;
  /// Per output: standardised inputs divided by the lengthscales, D×n
  /// (column = training point), so k*_i = σ_f² exp(−½‖z_i − z*‖²).
  std::vector<Eigen::MatrixXd> z_;
  std::vector<Eigen::MatrixXd> chol_;  ///< per output, Lᵀ (upper-triangular, n×n): the variance solve reads L row by row
  std::vector<Eigen::VectorXd> inv_lengthscale_;  ///< per output, 1 / l_d (D)
};

/// Preallocated scratch for GpModel::predict().
class GpWorkspace {
 public:
  explicit GpWorkspace(const GpModel& model);

 private:
  friend class GpModel;
  int n_ = 0, d_ = 0, p_ = 0;
  Eigen::VectorXd xs_;     ///< D, standardised query
  Eigen::VectorXd z_;      ///< D, standardised query / lengthscales
  Eigen::VectorXd kstar_;  ///< n, k(X, x*)
};

/// log p(y | X, θ) = −½ yᵀK⁻¹y − Σ log L_ii − n/2 log 2π  (Rasmussen & Williams
/// eq. (2.30)), K from Calandra eq. (8) evaluated on X (n×D) as given (no
/// standardisation). If grad is non-null it receives the analytic gradient
///   ∂/∂θ_j = ½ tr((ααᵀ − K⁻¹) ∂K/∂θ_j)
/// w.r.t. [log l_1 … log l_D, log σ_f, log σ_w] (size D + 2). If K is not
/// positive definite even with jitter, returns −infinity (grad set to 0).
double log_marginal_likelihood(const Eigen::MatrixXd& X, const Eigen::VectorXd& y,
                               const SeArdHyper& hyper, Eigen::VectorXd* grad = nullptr);

}  // namespace skinwbc::gp
