#include "components/gating/gating.h"

#include "components/common/text_model_reader.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace skinwbc::gating {
namespace {

[[noreturn]] void invalid(const std::string& what) { throw std::invalid_argument(what); }

std::string fmt(double v) { return common::format_exact(v); }

void quiet_libsvm(const char*) {}

}  // namespace

// ---------------------------------------------------------------------------
// GatingFeatures
// ---------------------------------------------------------------------------

GatingFeatures::GatingFeatures(GatingFeaturesConfig config) : config_(std::move(config)) {
  const int R = config_.num_regions;
  if (R < 1) invalid("GatingFeatures: num_regions must be >= 1, got " + std::to_string(R));
  if (config_.region_of_taxel.empty()) invalid("GatingFeatures: region_of_taxel is empty (no taxels)");
  std::vector<int> taxels_in_region(static_cast<std::size_t>(R), 0);
  for (std::size_t i = 0; i < config_.region_of_taxel.size(); ++i) {
    const int r = config_.region_of_taxel[i];
    if (r < -1 || r >= R) {
      invalid("GatingFeatures: region_of_taxel[" + std::to_string(i) + "] = " + std::to_string(r) +
              ", expected -1 (ignored) or 0.." + std::to_string(R - 1));
    }
    if (r >= 0) ++taxels_in_region[static_cast<std::size_t>(r)];
  }
  for (int r = 0; r < R; ++r) {
    if (taxels_in_region[static_cast<std::size_t>(r)] == 0)
      invalid("GatingFeatures: region " + std::to_string(r) + " has no taxel in region_of_taxel");
  }
  if (config_.include_q && config_.num_joints < 1)
    invalid("GatingFeatures: include_q needs num_joints >= 1, got " + std::to_string(config_.num_joints));
  if (!config_.include_q) config_.num_joints = 0;
  buffer_.assign(static_cast<std::size_t>(2 * R + 2 + config_.num_joints), 0.0);
}

const double* GatingFeatures::compute(const double* activations, std::size_t num_taxels_in,
                                      const double force[3], const double torque[3],
                                      const double* q, std::size_t num_q) {
  const std::size_t nt = config_.region_of_taxel.size();
  if (num_taxels_in != nt || activations == nullptr) {
    invalid("GatingFeatures::compute: activations has " + std::to_string(num_taxels_in) +
            " taxels, expected " + std::to_string(nt));
  }
  const std::size_t nq = static_cast<std::size_t>(config_.num_joints);
  if (config_.include_q && (num_q != nq || q == nullptr)) {
    invalid("GatingFeatures::compute: q has " + std::to_string(num_q) + " values, expected " +
            std::to_string(nq));
  }
  const int R = config_.num_regions;
  double* sum = buffer_.data();
  double* max = buffer_.data() + R;
  for (int r = 0; r < R; ++r) {
    sum[r] = 0.0;
    max[r] = -std::numeric_limits<double>::infinity();
  }
  for (std::size_t i = 0; i < nt; ++i) {
    const int r = config_.region_of_taxel[i];
    if (r < 0) continue;
    const double a = activations[i];
    if (!std::isfinite(a))
      invalid("GatingFeatures::compute: activation of taxel " + std::to_string(i) + " is not finite");
    sum[r] += a;
    if (a > max[r]) max[r] = a;
  }
  const double f = std::sqrt(force[0] * force[0] + force[1] * force[1] + force[2] * force[2]);
  const double t = std::sqrt(torque[0] * torque[0] + torque[1] * torque[1] + torque[2] * torque[2]);
  if (!std::isfinite(f) || !std::isfinite(t))
    invalid("GatingFeatures::compute: force or torque is not finite");
  buffer_[force_index()] = f;
  buffer_[torque_index()] = t;
  for (std::size_t j = 0; j < nq; ++j) {
    if (!std::isfinite(q[j]))
      invalid("GatingFeatures::compute: q[" + std::to_string(j) + "] is not finite");
    buffer_[force_index() + 2 + j] = q[j];
  }
  return buffer_.data();
}

// ---------------------------------------------------------------------------
// GatingClassifier
// ---------------------------------------------------------------------------

GatingClassifier::~GatingClassifier() = default;

// ---------------------------------------------------------------------------
// ThresholdGating
// ---------------------------------------------------------------------------

ThresholdGating::ThresholdGating(ThresholdGatingConfig config) : config_(std::move(config)) {
  if (config_.num_features == 0) invalid("ThresholdGating: num_features must be >= 1, got 0");
  if (config_.experts.empty()) invalid("ThresholdGating: experts is empty");
  if (config_.experts.size() > kMaxExperts) {
    invalid("ThresholdGating: " + std::to_string(config_.experts.size()) + " experts, at most " +
            std::to_string(kMaxExperts));
  }
  for (std::size_t j = 0; j < config_.experts.size(); ++j) {
    const ExpertThreshold& e = config_.experts[j];
    const std::string where = "ThresholdGating: experts[" + std::to_string(j) + "].";
    if (e.feature_indices.empty()) invalid(where + "feature_indices is empty");
    for (std::size_t k : e.feature_indices) {
      if (k >= config_.num_features) {
        invalid(where + "feature_indices contains " + std::to_string(k) + ", expected < num_features " +
                std::to_string(config_.num_features));
      }
    }
    if (!std::isfinite(e.on_threshold) || !std::isfinite(e.off_threshold))
      invalid(where + "on_threshold/off_threshold must be finite");
    if (e.off_threshold > e.on_threshold) {
      invalid(where + "off_threshold " + fmt(e.off_threshold) + " must be <= on_threshold " +
              fmt(e.on_threshold));
    }
    if (e.min_on_frames < 1) invalid(where + "min_on_frames must be >= 1, got " + std::to_string(e.min_on_frames));
    if (e.min_off_frames < 1)
      invalid(where + "min_off_frames must be >= 1, got " + std::to_string(e.min_off_frames));
  }
  run_.assign(config_.experts.size(), 0);
}

void ThresholdGating::reset() {
  std::fill(run_.begin(), run_.end(), 0);
  active_ = 0;
}

std::uint32_t ThresholdGating::classify(const double* features, std::size_t n) {
  if (n != config_.num_features || features == nullptr) {
    invalid("ThresholdGating::classify: got " + std::to_string(n) + " features, expected " +
            std::to_string(config_.num_features));
  }
  for (std::size_t j = 0; j < config_.experts.size(); ++j) {
    const ExpertThreshold& e = config_.experts[j];
    double a = 0.0;
    for (std::size_t k : e.feature_indices) a += features[k];
    const std::uint32_t bit = std::uint32_t{1} << j;
    int& run = run_[j];
    if (!std::isfinite(a)) {
      run = 0;  // hold the state: neither evidence of contact nor of release
      continue;
    }
    if ((active_ & bit) == 0) {
      run = a > e.on_threshold ? run + 1 : 0;
      if (run >= e.min_on_frames) {
        active_ |= bit;
        run = 0;
      }
    } else {
      run = a < e.off_threshold ? run + 1 : 0;
      if (run >= e.min_off_frames) {
        active_ &= ~bit;
        run = 0;
      }
    }
  }
  return active_;
}

// ---------------------------------------------------------------------------
// SvmGating
// ---------------------------------------------------------------------------

SvmGating::~SvmGating() = default;

SvmGating SvmGating::train(const Eigen::MatrixXd& features, const std::vector<int>& labels,
                           const SvmOptions& options) {
  const Eigen::Index n = features.rows(), D = features.cols();
  if (D < 1) invalid("SvmGating::train: features has 0 columns, expected >= 1");
  if (n < 2) invalid("SvmGating::train: features has " + std::to_string(n) + " rows, expected >= 2");
  if (static_cast<Eigen::Index>(labels.size()) != n) {
    invalid("SvmGating::train: labels has " + std::to_string(labels.size()) +
            " entries, expected one per feature row (" + std::to_string(n) + ")");
  }
  if (!features.allFinite()) invalid("SvmGating::train: features contains NaN or Inf");
  if (!(options.C > 0.0) || !std::isfinite(options.C))
    invalid("SvmGating::train: options.C must be finite and > 0, got " + fmt(options.C));
  if (!(options.gamma >= 0.0) || !std::isfinite(options.gamma))
    invalid("SvmGating::train: options.gamma must be finite and >= 0, got " + fmt(options.gamma));
  if (!(options.cache_mb > 0.0)) invalid("SvmGating::train: options.cache_mb must be > 0");
  if (!(options.tolerance > 0.0)) invalid("SvmGating::train: options.tolerance must be > 0");
  std::set<int> distinct;
  int max_label = kNoContactLabel;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const int l = labels[i];
    if (l < kNoContactLabel || l >= static_cast<int>(kMaxExperts)) {
      invalid("SvmGating::train: labels[" + std::to_string(i) + "] = " + std::to_string(l) +
              ", expected -1 (no contact) or an expert index 0.." + std::to_string(kMaxExperts - 1));
    }
    distinct.insert(l);
    max_label = std::max(max_label, l);
  }
  if (distinct.size() < 2) {
    invalid("SvmGating::train: labels contain " + std::to_string(distinct.size()) +
            " distinct class(es), expected >= 2");
  }

  SvmGating g;
  g.num_features_ = static_cast<std::size_t>(D);
  g.num_experts_ = static_cast<std::size_t>(max_label + 1);
  g.kernel_ = options.kernel;
  g.gamma_ = options.gamma > 0.0 ? options.gamma : 1.0 / static_cast<double>(D);
  g.mean_.assign(g.num_features_, 0.0);
  g.std_.assign(g.num_features_, 1.0);
  if (options.standardise) {
    for (Eigen::Index d = 0; d < D; ++d) {
      const double m = features.col(d).mean();
      const double s = std::sqrt((features.col(d).array() - m).square().mean());
      g.mean_[static_cast<std::size_t>(d)] = m;
      g.std_[static_cast<std::size_t>(d)] = s > 1e-12 * std::max(1.0, std::abs(m)) ? s : 1.0;
    }
  }

  // Dense libsvm problem: every feature is a node (index d+1), -1 terminated.
  const std::size_t stride = g.num_features_ + 1;
  std::vector<svm_node> nodes(static_cast<std::size_t>(n) * stride);
  std::vector<svm_node*> rows(static_cast<std::size_t>(n));
  std::vector<double> y(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    svm_node* row = nodes.data() + static_cast<std::size_t>(i) * stride;
    for (Eigen::Index d = 0; d < D; ++d) {
      const auto du = static_cast<std::size_t>(d);
      row[d].index = static_cast<int>(d + 1);
      row[d].value = (features(i, d) - g.mean_[du]) / g.std_[du];
    }
    row[D].index = -1;
    row[D].value = 0.0;
    rows[static_cast<std::size_t>(i)] = row;
    y[static_cast<std::size_t>(i)] = labels[static_cast<std::size_t>(i)];
  }
  svm_problem prob{};
  prob.l = static_cast<int>(n);
  prob.y = y.data();
  prob.x = rows.data();

  svm_parameter param{};
  param.svm_type = C_SVC;
  param.kernel_type = options.kernel == SvmKernel::kRbf ? RBF : LINEAR;
  param.degree = 3;
  param.gamma = g.gamma_;
  param.coef0 = 0.0;
  param.cache_size = options.cache_mb;
  param.eps = options.tolerance;
  param.C = options.C;
  param.nr_weight = 0;
  param.weight_label = nullptr;
  param.weight = nullptr;
  param.nu = 0.5;
  param.p = 0.1;
  param.shrinking = 1;
  param.probability = 0;
  if (const char* err = svm_check_parameter(&prob, &param))
    invalid(std::string("SvmGating::train: libsvm rejected the parameters: ") + err);

  svm_set_print_string_function(&quiet_libsvm);
  svm_model* model = svm_train(&prob, &param);
  if (model == nullptr) throw std::runtime_error("SvmGating::train: svm_train returned no model");

  // Copy the model content out; the SVs point into `nodes` (free_sv = 0).
  const int K = model->nr_class;
  const int L = model->l;
  g.num_classes_ = K;
  g.num_sv_ = static_cast<std::size_t>(L);
  g.labels_.assign(model->label, model->label + K);
  g.nsv_.assign(model->nSV, model->nSV + K);
  g.rho_.assign(model->rho, model->rho + K * (K - 1) / 2);
  g.sv_coef_.resize(static_cast<std::size_t>(K - 1) * g.num_sv_);
  for (int k = 0; k < K - 1; ++k)
    std::copy(model->sv_coef[k], model->sv_coef[k] + L, g.sv_coef_.begin() + static_cast<std::ptrdiff_t>(k) * L);
  g.sv_.assign(g.num_sv_ * g.num_features_, 0.0);
  for (int i = 0; i < L; ++i) {
    for (const svm_node* p = model->SV[i]; p->index != -1; ++p)
      g.sv_[static_cast<std::size_t>(i) * g.num_features_ + static_cast<std::size_t>(p->index - 1)] = p->value;
  }
  svm_free_and_destroy_model(&model);
  g.check_and_build_view("SvmGating::train");
  return g;
}

void SvmGating::check_and_build_view(const std::string& where) {
  const std::size_t D = num_features_, L = num_sv_;
  const auto K = static_cast<std::size_t>(num_classes_);
  auto fail = [&](const std::string& what) { throw std::runtime_error(where + ": " + what); };
  if (K < 2) fail("model has " + std::to_string(K) + " classes, expected >= 2");
  if (labels_.size() != K || nsv_.size() != K || rho_.size() != K * (K - 1) / 2 ||
      sv_coef_.size() != (K - 1) * L || sv_.size() != L * D || mean_.size() != D || std_.size() != D)
    fail("inconsistent model sizes");
  long total = 0;
  for (int c : nsv_) {
    if (c < 0) fail("negative support-vector count");
    total += c;
  }
  if (total != static_cast<long>(L))
    fail("per-class support-vector counts sum to " + std::to_string(total) + ", expected " + std::to_string(L));

  const std::size_t stride = D + 1;
  sv_nodes_.resize(L * stride);
  sv_ptrs_.resize(L);
  for (std::size_t i = 0; i < L; ++i) {
    svm_node* row = sv_nodes_.data() + i * stride;
    for (std::size_t d = 0; d < D; ++d) row[d] = svm_node{static_cast<int>(d + 1), sv_[i * D + d]};
    row[D] = svm_node{-1, 0.0};
    sv_ptrs_[i] = row;
  }
  sv_coef_rows_.resize(K - 1);
  for (std::size_t k = 0; k + 1 < K; ++k) sv_coef_rows_[k] = sv_coef_.data() + k * L;

  view_ = svm_model{};
  view_.param.svm_type = C_SVC;
  view_.param.kernel_type = kernel_ == SvmKernel::kRbf ? RBF : LINEAR;
  view_.param.degree = 3;
  view_.param.gamma = gamma_;
  view_.nr_class = num_classes_;
  view_.l = static_cast<int>(L);
  view_.SV = sv_ptrs_.data();
  view_.sv_coef = sv_coef_rows_.data();
  view_.rho = rho_.data();
  view_.label = labels_.data();
  view_.nSV = nsv_.data();
  view_.free_sv = 0;  // never handed to svm_free_*: the storage is ours

  query_.resize(stride);
  for (std::size_t d = 0; d < D; ++d) query_[d] = svm_node{static_cast<int>(d + 1), 0.0};
  query_[D] = svm_node{-1, 0.0};
  kvalue_.assign(L, 0.0);
  start_.assign(K, 0);
  for (std::size_t c = 1; c < K; ++c) start_[c] = start_[c - 1] + nsv_[c - 1];
  vote_.assign(K, 0);
}

void SvmGating::standardise_query(const double* features, std::size_t n) {
  if (n != num_features_ || features == nullptr) {
    invalid("SvmGating::classify: got " + std::to_string(n) + " features, expected " +
            std::to_string(num_features_));
  }
  for (std::size_t d = 0; d < n; ++d) query_[d].value = (features[d] - mean_[d]) / std_[d];
}

// Same one-vs-one decision as libsvm 3.24 svm_predict_values (C_SVC), on
// preallocated buffers: dec_p = Σ coef·K(x, sv) − rho_p; positive → vote i.
int SvmGating::predict_index() {
  const std::size_t D = num_features_, L = num_sv_;
  for (std::size_t i = 0; i < L; ++i) {
    const double* sv = sv_.data() + i * D;
    double acc = 0.0;
    if (kernel_ == SvmKernel::kRbf) {
      for (std::size_t d = 0; d < D; ++d) {
        const double diff = query_[d].value - sv[d];
        acc += diff * diff;
      }
      kvalue_[i] = std::exp(-gamma_ * acc);
    } else {
      for (std::size_t d = 0; d < D; ++d) acc += query_[d].value * sv[d];
      kvalue_[i] = acc;
    }
  }
  const int K = num_classes_;
  std::fill(vote_.begin(), vote_.end(), 0);
  std::size_t p = 0;
  for (int i = 0; i < K; ++i) {
    for (int j = i + 1; j < K; ++j) {
      const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
      const auto si = static_cast<std::size_t>(start_[ui]), sj = static_cast<std::size_t>(start_[uj]);
      const auto ci = static_cast<std::size_t>(nsv_[ui]), cj = static_cast<std::size_t>(nsv_[uj]);
      const double* coef1 = sv_coef_rows_[uj - 1];
      const double* coef2 = sv_coef_rows_[ui];
      double sum = 0.0;
      for (std::size_t k = 0; k < ci; ++k) sum += coef1[si + k] * kvalue_[si + k];
      for (std::size_t k = 0; k < cj; ++k) sum += coef2[sj + k] * kvalue_[sj + k];
      sum -= rho_[p++];
      if (sum > 0) ++vote_[ui];
      else ++vote_[uj];
    }
  }
  std::size_t best = 0;
  for (std::size_t c = 1; c < vote_.size(); ++c)
    if (vote_[c] > vote_[best]) best = c;
  return labels_[best];
}

int SvmGating::predict_label(const double* features, std::size_t n) {
  standardise_query(features, n);
  return predict_index();
}

std::uint32_t SvmGating::classify(const double* features, std::size_t n) {
  const int label = predict_label(features, n);
  return label < 0 ? 0u : std::uint32_t{1} << label;
}

int SvmGating::classify_libsvm(const double* features, std::size_t n) {
  standardise_query(features, n);
  return static_cast<int>(std::lround(svm_predict(&view_, query_.data())));
}

// ---------------------------------------------------------------------------
// Model file
// ---------------------------------------------------------------------------

namespace {

inline constexpr const char* kGatingFileMagic = "skinwbc-gating";
inline constexpr int kGatingFileVersion = 1;

using Reader = common::TextModelReader;

std::vector<int> ints(Reader& r, const std::string& key, std::size_t count) {
  std::vector<int> v;
  for (const auto& s : r.keyed(key, count)) v.push_back(static_cast<int>(r.to_int(s)));
  return v;
}

}  // namespace

void SvmGating::save(const std::string& path) const {
  std::ofstream os(path);
  if (!os) throw std::runtime_error("file " + path + ": cannot open for writing");
  const std::size_t D = num_features_, L = num_sv_;
  const auto K = static_cast<std::size_t>(num_classes_);
  auto row = [&](const char* key, const auto& v) {
    os << key;
    for (const auto& x : v) os << ' ' << fmt(static_cast<double>(x));
    os << '\n';
  };
  os << kGatingFileMagic << ' ' << kGatingFileVersion << '\n';
  os << "# SVM gating network (Calandra sec. III-A): libsvm C-SVC one-vs-one, standardised features\n";
  os << "features " << D << '\n' << "experts " << num_experts_ << '\n';
  os << "kernel " << (kernel_ == SvmKernel::kRbf ? "rbf" : "linear") << '\n';
  os << "gamma " << fmt(gamma_) << '\n';
  row("mean", mean_);
  row("std", std_);
  os << "classes " << K << '\n';
  row("labels", labels_);
  row("nsv", nsv_);
  row("rho", rho_);
  os << "support_vectors " << L << '\n';
  for (std::size_t i = 0; i < L; ++i) {
    for (std::size_t k = 0; k + 1 < K; ++k) os << (k ? " " : "") << fmt(sv_coef_[k * L + i]);
    for (std::size_t d = 0; d < D; ++d) os << ' ' << fmt(sv_[i * D + d]);
    os << '\n';
  }
  os << "end\n";
  os.flush();
  if (!os) throw std::runtime_error("file " + path + ": write failed");
}

SvmGating SvmGating::load(const std::string& path, std::size_t expected_features) {
  Reader r(path);
  {
    const auto t = r.next("header");
    if (t[0] != kGatingFileMagic || t.size() != 2) {
      r.fail(std::string("not a gating model file (expected '") + kGatingFileMagic + " " +
             std::to_string(kGatingFileVersion) + "', got '" + t[0] + "')");
    }
    const long version = r.to_int(t[1]);
    if (version != kGatingFileVersion) {
      throw std::runtime_error("file " + path + ": version " + std::to_string(version) +
                               " not supported (expected " + std::to_string(kGatingFileVersion) + ")");
    }
  }
  SvmGating g;
  g.num_features_ = static_cast<std::size_t>(r.count("features", 1, 1 << 20));
  if (g.num_features_ != expected_features) {
    throw std::runtime_error("file " + path + ": model has " + std::to_string(g.num_features_) +
                             " features, expected " + std::to_string(expected_features));
  }
  const std::size_t D = g.num_features_;
  g.num_experts_ = static_cast<std::size_t>(r.count("experts", 0, static_cast<long>(kMaxExperts)));
  {
    const auto k = r.keyed("kernel", 1)[0];
    if (k == "rbf") g.kernel_ = SvmKernel::kRbf;
    else if (k == "linear") g.kernel_ = SvmKernel::kLinear;
    else r.fail("kernel '" + k + "' unknown, expected 'rbf' or 'linear'");
  }
  g.gamma_ = r.doubles("gamma", 1)[0];
  if (!(g.gamma_ > 0.0)) r.fail("gamma must be > 0");
  g.mean_ = r.doubles("mean", D);
  g.std_ = r.doubles("std", D);
  for (double s : g.std_)
    if (!(s > 0.0)) r.fail("std values must be > 0");
  g.num_classes_ = static_cast<int>(r.count("classes", 2, static_cast<long>(kMaxExperts) + 1));
  const auto K = static_cast<std::size_t>(g.num_classes_);
  g.labels_ = ints(r, "labels", K);
  for (int l : g.labels_) {
    if (l < kNoContactLabel || l >= static_cast<int>(g.num_experts_)) {
      r.fail("label " + std::to_string(l) + " out of range, expected -1.." +
             std::to_string(static_cast<long>(g.num_experts_) - 1));
    }
  }
  g.nsv_ = ints(r, "nsv", K);
  g.rho_ = r.doubles("rho", K * (K - 1) / 2);
  g.num_sv_ = static_cast<std::size_t>(r.count("support_vectors", 1, 1L << 30));
  const std::size_t L = g.num_sv_;
  long total = 0;
  for (int c : g.nsv_) {
    if (c < 0) r.fail("negative support-vector count in 'nsv'");
    total += c;
  }
  if (total != static_cast<long>(L)) {
    r.fail("'nsv' sums to " + std::to_string(total) + ", expected support_vectors " +
           std::to_string(L));
  }
  g.sv_coef_.assign((K - 1) * L, 0.0);
  g.sv_.assign(L * D, 0.0);
  for (std::size_t i = 0; i < L; ++i) {
    const auto t = r.next("support vector " + std::to_string(i));
    if (t.size() != K - 1 + D) {
      r.fail("support vector " + std::to_string(i) + " has " + std::to_string(t.size()) +
             " values, expected " + std::to_string(K - 1 + D) + " (" + std::to_string(K - 1) +
             " coefficients + " + std::to_string(D) + " features)");
    }
    for (std::size_t k = 0; k + 1 < K; ++k) g.sv_coef_[k * L + i] = r.to_double(t[k]);
    for (std::size_t d = 0; d < D; ++d) g.sv_[i * D + d] = r.to_double(t[K - 1 + d]);
  }
  {
    const auto t = r.next("'end'");
    if (t.size() != 1 || t[0] != "end") r.fail("expected 'end', got '" + t[0] + "'");
  }
  g.check_and_build_view("file " + path);
  return g;
}

}  // namespace skinwbc::gating
