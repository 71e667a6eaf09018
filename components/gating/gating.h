#pragma once
/// @file
/// Gating network of the mixture of contact experts, Calandra et al.,
/// section III-A:
///
///   τ = τ_ID(q, q̇, q̈) + Σ_{j ∈ J} f_j(q, F)                 Calandra eq. (6)
///   J = g(q, s, F)                                             (gating network)
///
/// g is a classifier that selects which contact experts f_j are active. This
/// file holds its algorithms (plain C++, no DDS):
///
///   - GatingFeatures  builds the fixed-size feature vector x = φ(s, F, T, q)
///                     from the cleaned skin activations s, the wrench and
///                     optionally the joint positions, into a preallocated
///                     buffer (no allocation per cycle).
///   - GatingClassifier the interface: classify(x) → bitmask of active
///                     experts, bit j = expert j (at most kMaxExperts).
///   - ThresholdGating the heuristic gating the paper suggests for simple
///                     tasks: thresholds on the tactile activation, with
///                     hysteresis and debouncing (no allocation per cycle).
///   - SvmGating       the learned gating: one multi-class C-SVC (libsvm,
///                     one-vs-one) over standardised features; class k →
///                     bit k, "no contact" → 0 (no allocation per cycle).
///
/// Feature layout (GatingFeatures, R regions, n_q joints):
///
///   index              value
///   [0, R)             sum of activations of region r       sum_index(r)
///   [R, 2R)            max of activations of region r       max_index(r)
///   2R                 |F| (Euclidean norm of the force)     force_index()
///   2R + 1             |T| (Euclidean norm of the torque)    torque_index()
///   [2R + 2, +n_q)     q_i, only if include_q                q_index(i)
///
/// Errors: bad configuration or wrong sizes throw std::invalid_argument
/// naming the field, the expected and the received value; model-file
/// problems throw std::runtime_error naming the file (and line).

#include <Eigen/Core>

#include <libsvm/svm.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace skinwbc::gating {

/// Experts are reported as bits of a std::uint32_t.
inline constexpr std::size_t kMaxExperts = 32;

// ---------------------------------------------------------------------------
// Features
// ---------------------------------------------------------------------------

struct GatingFeaturesConfig {
  /// region_of_taxel[i] = region (0 … num_regions−1) of taxel i, or −1 to
  /// ignore the taxel (e.g. a dead taxel). Its size is the taxel count.
  std::vector<int> region_of_taxel;
  int num_regions = 0;      ///< R ≥ 1; every region needs at least one taxel
  bool include_q = false;   ///< append the joint positions q to the features
  int num_joints = 0;       ///< n_q, used only if include_q
};

/// Inputs (per cycle):  cleaned activations s (num_taxels values, expected
///   ≥ 0 after the skin filter), force F (3), torque T (3), q (num_joints,
///   only read if include_q).
/// Output: x = φ(s, F, T, q), size() values, layout in the file comment.
/// compute() never allocates; it throws std::invalid_argument on a size
/// mismatch or a non-finite input (the message names the element).
class GatingFeatures {
 public:
  explicit GatingFeatures(GatingFeaturesConfig config);

  /// Computes the features into the internal buffer and returns it.
  /// `q` may be null when include_q is false.
  const double* compute(const double* activations, std::size_t num_taxels, const double force[3],
                        const double torque[3], const double* q = nullptr,
                        std::size_t num_q = 0);

  const double* data() const { return buffer_.data(); }
  std::size_t size() const { return buffer_.size(); }

  std::size_t num_taxels() const { return config_.region_of_taxel.size(); }
  int num_regions() const { return config_.num_regions; }
  std::size_t sum_index(int region) const { return static_cast<std::size_t>(region); }
  std::size_t max_index(int region) const {
    return static_cast<std::size_t>(config_.num_regions + region);
  }
  std::size_t force_index() const { return static_cast<std::size_t>(2 * config_.num_regions); }
  std::size_t torque_index() const { return force_index() + 1; }
  std::size_t q_index(int joint) const { return force_index() + 2 + static_cast<std::size_t>(joint); }

 private:
  GatingFeaturesConfig config_;
  std::vector<double> buffer_;
};

// ---------------------------------------------------------------------------
// Classifier interface
// ---------------------------------------------------------------------------

class GatingClassifier {
 public:
  virtual ~GatingClassifier();
  /// Returns the bitmask of active experts (bit j = expert j) for the
  /// feature vector `features` of n values. Real-time: must not allocate.
  virtual std::uint32_t classify(const double* features, std::size_t n) = 0;
  virtual std::size_t num_experts() const = 0;
};

// ---------------------------------------------------------------------------
// Threshold (heuristic) gating
// ---------------------------------------------------------------------------

struct ExpertThreshold {
  /// Feature indices whose values are summed into the activation a_j of this
  /// expert, typically GatingFeatures::sum_index(r) of its region(s).
  std::vector<std::size_t> feature_indices;
  double on_threshold = 1.0;   ///< a_j > on_threshold counts towards switching on
  double off_threshold = 0.5;  ///< a_j < off_threshold counts towards switching off (≤ on)
  int min_on_frames = 1;       ///< consecutive frames above on_threshold to switch on (≥ 1)
  int min_off_frames = 1;      ///< consecutive frames below off_threshold to switch off (≥ 1)
};

struct ThresholdGatingConfig {
  std::size_t num_features = 0;         ///< expected n of classify()
  std::vector<ExpertThreshold> experts; ///< expert j = experts[j], at most kMaxExperts
};

/// Heuristic gating ("thresholds on the activation of the tactile sensors",
/// Calandra sec. III-A), per expert j with activation a_j = Σ_{i∈I_j} x_i:
///
///   inactive → active   after min_on_frames consecutive frames a_j > on_threshold
///   active → inactive   after min_off_frames consecutive frames a_j < off_threshold
///
/// A frame that breaks a run resets that run's counter, so a spike shorter
/// than min_on_frames never activates and a dip shorter than min_off_frames
/// never deactivates; values in [off_threshold, on_threshold] keep the state
/// (hysteresis). A non-finite a_j counts as neither above nor below (holds the
/// state and resets both counters). classify() never allocates.
class ThresholdGating final : public GatingClassifier {
 public:
  explicit ThresholdGating(ThresholdGatingConfig config);

  std::uint32_t classify(const double* features, std::size_t n) override;
  std::size_t num_experts() const override { return config_.experts.size(); }

  /// Current mask without advancing the state.
  std::uint32_t active() const { return active_; }
  /// All experts inactive, counters cleared.
  void reset();

 private:
  ThresholdGatingConfig config_;
  std::vector<int> run_;    ///< frames of the current on-run (inactive) or off-run (active)
  std::uint32_t active_ = 0;
};

// ---------------------------------------------------------------------------
// SVM gating
// ---------------------------------------------------------------------------

/// Training label of a sample without contact; labels ≥ 0 are expert indices.
inline constexpr int kNoContactLabel = -1;

enum class SvmKernel { kRbf, kLinear };

struct SvmOptions {
  double C = 10.0;                   ///< C-SVC penalty, > 0
  double gamma = 0.0;                ///< RBF width in standardised units; 0 → 1 / num_features
  SvmKernel kernel = SvmKernel::kRbf;
  bool standardise = true;           ///< x ← (x − mean) / std per feature (population std; constant feature → std 1)
  double cache_mb = 100.0;           ///< libsvm kernel cache
  double tolerance = 1e-3;           ///< libsvm stopping tolerance (eps)
};

/// Learned gating: J = g(x) by one multi-class C-SVC (libsvm trains the
/// k(k−1)/2 one-vs-one machines and votes). Class k (label k ≥ 0) → bit k;
/// kNoContactLabel → mask 0. Exactly one class is predicted, so at most one
/// bit is set.
///
/// Prediction is done by this class, not by svm_predict(): libsvm 3.24's
/// svm_predict / svm_predict_values malloc() their kernel-value, vote and
/// decision-value arrays on every call. classify() re-implements the same
/// one-vs-one decision (same kernel, coefficient, rho and vote order as
/// svm_predict_values) on buffers allocated once, and writes the
/// standardised query into a preallocated svm_node array. classify_libsvm()
/// calls svm_predict on the same model for cross-checking (allocates).
///
/// Model file (save / load), text, version 1, doubles as %.17g so a loaded
/// model predicts bit-identically (libsvm's own svm_save_model writes the
/// support vectors with only 8 significant digits):
///
///   skinwbc-gating 1
///   features D
///   experts E
///   kernel rbf|linear
///   gamma g
///   mean m_1 … m_D                 (standardisation; 0 if disabled)
///   std  s_1 … s_D                 (1 if disabled)
///   classes K
///   labels l_1 … l_K               (libsvm class order; expert index or −1)
///   nsv n_1 … n_K                  (support vectors per class)
///   rho r_1 … r_{K(K−1)/2}
///   support_vectors L
///   L lines: c_1 … c_{K−1} x_1 … x_D   (sv_coef column, standardised SV)
///   end
class SvmGating final : public GatingClassifier {
 public:
  /// labels[i] ∈ {kNoContactLabel, 0 … kMaxExperts−1} is the class of row i
  /// of `features` (one sample per row). num_experts() = max label + 1. At
  /// least two distinct labels are required. Throws std::invalid_argument.
  static SvmGating train(const Eigen::MatrixXd& features, const std::vector<int>& labels,
                         const SvmOptions& options = {});

  /// Reads a file written by save(); throws std::runtime_error naming the
  /// file (and line) on open failure, wrong magic or version, a feature
  /// count different from expected_features, or a corrupt body.
  static SvmGating load(const std::string& path, std::size_t expected_features);

  void save(const std::string& path) const;

  SvmGating(SvmGating&&) = default;
  SvmGating& operator=(SvmGating&&) = default;
  SvmGating(const SvmGating&) = delete;
  SvmGating& operator=(const SvmGating&) = delete;
  ~SvmGating() override;

  /// Real-time path; never allocates (throws std::invalid_argument if n is
  /// not num_features()).
  std::uint32_t classify(const double* features, std::size_t n) override;
  std::size_t num_experts() const override { return num_experts_; }

  /// The predicted training label (expert index or kNoContactLabel).
  int predict_label(const double* features, std::size_t n);
  /// Same decision via libsvm's svm_predict on the same model. Allocates
  /// inside libsvm; for tests and offline tools only.
  int classify_libsvm(const double* features, std::size_t n);

  std::size_t num_features() const { return num_features_; }
  std::size_t num_support_vectors() const { return num_sv_; }
  int num_classes() const { return num_classes_; }

 private:
  SvmGating() = default;
  void check_and_build_view(const std::string& where);
  void standardise_query(const double* features, std::size_t n);
  int predict_index();

  std::size_t num_features_ = 0;
  std::size_t num_experts_ = 0;
  SvmKernel kernel_ = SvmKernel::kRbf;
  double gamma_ = 0.0;
  std::vector<double> mean_, std_;

  // libsvm model content, owned here (standardised units).
  int num_classes_ = 0;
  std::size_t num_sv_ = 0;
  std::vector<int> labels_;           ///< K, libsvm class order
  std::vector<int> nsv_;              ///< K
  std::vector<double> rho_;           ///< K(K−1)/2
  std::vector<double> sv_coef_;       ///< (K−1) × L, row-major
  std::vector<double> sv_;            ///< L × D, row-major (dense copy for classify)
  std::vector<svm_node> sv_nodes_;    ///< L × (D+1), index-terminated, for the libsvm view
  std::vector<svm_node*> sv_ptrs_;    ///< L
  std::vector<double*> sv_coef_rows_; ///< K−1
  svm_model view_{};                  ///< points into the vectors above; free_sv = 0

  // Per-call workspace, allocated once.
  std::vector<svm_node> query_;       ///< D+1, standardised query, index −1 terminated
  std::vector<double> kvalue_;        ///< L
  std::vector<int> start_;            ///< K
  std::vector<int> vote_;             ///< K
};

}  // namespace skinwbc::gating
