/// skinwbc_train: train a model file, by command line.
///
///   skinwbc_train gp --csv data.csv --inputs q0,q1,q2,q3,fx,fy,fz
///                 --outputs t0,t1,t2,t3 --out expert0.gp [--restarts 3] [--seed 1]
///
/// Fits the exact GP of Calandra eqs. (8)-(10) (SE-ARD kernel,
/// hyperparameters by maximising the log marginal likelihood with L-BFGS
/// and restarts) and writes the versioned model file skinwbc_gp_expert
/// loads. Prints the log marginal likelihood per output. Bad input — a
/// missing column, a non-numeric field, a ragged row — fails with the file,
/// line and column, and exit code 2; nothing is written then. A recorded
/// topic becomes such a table with `skinwbc_recording csv DIR TOPIC`.
///
///   skinwbc_train gp --recording DIR [--recording DIR2 ...] --target contact|id
///                 --out model.gp [--expert 0] [--max-samples 500] [--stride 2]
///
/// Trains straight from recordings (skinwbc_record, docs/RECORDING.md),
/// joined by cycle, the same sets the experiment trains on:
///   contact: a contact expert (Calandra IV-C): inputs [q (4), F (3)], the
///            optimizer's `control_terms` q and the F/T reader's `ft` force;
///            targets u − τ_ID; over the cycles whose `experts` mask selects
///            `--expert` (experiment::contact_training_set);
///   id:      the learned ID model (IV-B): inputs [q, q̇, q̈] (q̈ by a
///            Savitzky-Golay fit), targets u, from contact-free
///            `control_terms` (id::build_id_dataset).
/// Several recordings are stacked. A recording without a needed topic fails
/// naming the directory and the topic.
///
///   skinwbc_train svm --recording DIR [--recording DIR2 ...] --out gating.svm
///                 [--n-regions 4] [--C 10 --gamma 0 | --no-search] [--holdout 0.25] ...
///
/// Trains the gating network g of Calandra eq. (6) from recordings
/// (skinwbc_record, docs/RECORDING.md): the skin reader's `skin`
/// (SkinActivation), the F/T reader's `ft` (Wrench) and the sim's
/// `contact_truth` (ContactTruth), joined by cycle; cycles the skin reader
/// calibrates or the F/T reader tares on are left out (the gating answers
/// "no expert" there without its classifier). Features are
/// gating::GatingFeatures over the same regions skinwbc_gating_classifier
/// uses (taxel i of N in region floor(i R / N)); the label of a cycle is
/// expert 0 when anything touches the forearm (`--labels any`) or expert i
/// for obstacle i (`--labels obstacle`), "no contact" otherwise. The SVM is
/// gating::SvmGating::train (libsvm C-SVC); C and gamma are picked by a grid
/// search with cross validation on the training blocks unless given. Cycles are split into blocks of
/// `--block` cycles and a fixed-seed share `--holdout` of the blocks of each
/// class is held out: neighbouring 1 kHz samples are nearly equal, so a
/// per-sample split would test on copies of training samples. Prints the
/// training and the held-out accuracy (with the majority-class share and the
/// balanced accuracy) and writes the model file
/// `skinwbc_gating_classifier mode=svm model=FILE n_regions=R` loads.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "components/experiment/analysis.h"
#include "components/gating/gating.h"
#include "components/id/id_dataset.h"
#include "components/gp/gp_model_file.h"
#include "components/gp/gp_regression.h"
#include "components/recorder/recording.h"
#include "components/runtime/types.h"
#include "components/tools/csv_table.h"

using namespace skinwbc;

namespace {

// ---------------------------------------------------------------------------
// gp
// ---------------------------------------------------------------------------

struct GpArgs {
  std::string csv, inputs, outputs, out;
  std::vector<std::string> recordings;
  std::string target = "contact";
  std::string terms_topic = "control_terms", ft_topic = "ft", experts_topic = "experts";
  int expert = 0;
  int stride = 2;            // contact: every n-th selected cycle (the experiment's)
  int max_samples = 500;     // per recording
  int restarts = 3, max_iterations = 200;
  std::uint64_t seed = 1;
};

template <typename T>
std::vector<T> read_sorted(const std::string& dir, const std::string& topic);

// The training table of `a.target` from each recording, stacked.
void recording_set(const GpArgs& a, Eigen::MatrixXd& X, Eigen::MatrixXd& Y,
                   std::vector<std::string>& in_cols, std::vector<std::string>& out_cols) {
  std::vector<Eigen::MatrixXd> xs, ys;
  for (const auto& dir : a.recordings) {
    const auto terms = read_sorted<msg::ControlTerms>(dir, a.terms_topic);
    if (a.target == "contact") {
      const auto ft = read_sorted<msg::Wrench>(dir, a.ft_topic);
      const auto experts = read_sorted<msg::ExpertActivation>(dir, a.experts_topic);
      const auto set = experiment::contact_training_set(
          terms, ft, experts, a.expert, static_cast<std::size_t>(a.stride),
          static_cast<std::size_t>(a.max_samples));
      std::printf("skinwbc_train gp: %s: expert %d selected on %zu cycles, %lld rows kept\n",
                  dir.c_str(), a.expert, set.active_cycles, static_cast<long long>(set.x.rows()));
      xs.push_back(set.x);
      ys.push_back(set.y);
    } else {
      id::IdDatasetOptions io;
      io.max_samples = a.max_samples;
      const auto set = id::build_id_dataset(terms, io);
      std::printf("skinwbc_train gp: %s: %lld contact-free rows\n", dir.c_str(),
                  static_cast<long long>(set.X.rows()));
      xs.push_back(set.X);
      ys.push_back(set.Y);
    }
  }
  Eigen::Index rows = 0;
  for (const auto& x : xs) rows += x.rows();
  if (rows < 10) {
    throw std::runtime_error("the recordings give " + std::to_string(rows) +
                             " training rows for --target " + a.target + " (need >= 10)" +
                             (a.target == "contact" ? "; did the gating select expert " +
                                                          std::to_string(a.expert) + " at all?"
                                                    : ""));
  }
  X.resize(rows, xs.front().cols());
  Y.resize(rows, ys.front().cols());
  Eigen::Index r = 0;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    X.middleRows(r, xs[i].rows()) = xs[i];
    Y.middleRows(r, ys[i].rows()) = ys[i];
    r += xs[i].rows();
  }
  if (a.target == "contact") {
    in_cols = {"q0", "q1", "q2", "q3", "fx", "fy", "fz"};
  } else {
    for (const char* v : {"q", "qd", "qdd"}) {
      for (int j = 0; j < id::kIdJoints; ++j) in_cols.push_back(v + std::to_string(j));
    }
  }
  for (Eigen::Index j = 0; j < Y.cols(); ++j) out_cols.push_back("tau" + std::to_string(j));
}

int train_gp(const GpArgs& a) {
  Eigen::MatrixXd X, Y;
  std::vector<std::string> in_cols, out_cols;
  if (!a.recordings.empty()) {
    recording_set(a, X, Y, in_cols, out_cols);
  } else {
    if (a.inputs.empty() || a.outputs.empty()) {
      throw std::invalid_argument("gp --csv needs --inputs and --outputs (the column names)");
    }
    const auto table = tools::read_csv(a.csv);
    in_cols = tools::split_list(a.inputs);
    out_cols = tools::split_list(a.outputs);
    X = table.select(in_cols);
    Y = table.select(out_cols);
  }
  gp::TrainOptions opt;
  opt.restarts = a.restarts;
  opt.max_iterations = a.max_iterations;
  opt.seed = a.seed;
  gp::TrainReport report;
  const auto model = gp::GpModel::train(X, Y, opt, &report);
  gp::save_model(model, a.out);
  std::printf("skinwbc_train gp: %lld samples, %zu inputs, %zu outputs -> %s (%.2f s)\n",
              static_cast<long long>(X.rows()), in_cols.size(), out_cols.size(), a.out.c_str(),
              report.seconds);
  for (std::size_t p = 0; p < out_cols.size(); ++p) {
    std::printf("  %-12s log marginal likelihood %.4f, noise std %.4g\n", out_cols[p].c_str(),
                report.outputs[p].log_marginal_likelihood, model.noise_std(static_cast<int>(p)));
  }
  return 0;
}

// ---------------------------------------------------------------------------
// svm
// ---------------------------------------------------------------------------

struct SvmArgs {
  std::vector<std::string> recordings;
  std::string out;
  std::string skin_topic = "skin", ft_topic = "ft", truth_topic = "contact_truth";
  int n_regions = 4;       // skinwbc_gating_classifier's default
  int n_taxels = 0;        // 0: as recorded
  std::string labels = "any";
  double C = gating::SvmOptions{}.C;
  double gamma = gating::SvmOptions{}.gamma;
  std::string kernel = "rbf";
  bool no_standardise = false;
  double tolerance = gating::SvmOptions{}.tolerance;
  double holdout = 0.25;
  std::uint64_t block = 100;
  std::uint64_t seed = 1;
  int stride = 1;
  bool search = true;  // off with --no-search or when --C / --gamma are given
};

struct Dataset {
  std::vector<double> x;              // row-major, one row of `dim` per sample
  std::vector<int> label;             // gating::kNoContactLabel or an expert index
  std::vector<std::uint64_t> block;   // split unit: (recording, cycle / block)
  std::size_t dim = 0;
  std::size_t rows() const { return label.size(); }
};

std::string class_name(int label) {
  return label == gating::kNoContactLabel ? "no contact" : "expert " + std::to_string(label);
}

// Index of the sample of `cycle` in `samples` (sorted by cycle, as
// recorded), or -1.
template <typename T>
long find_cycle(const std::vector<T>& samples, std::uint64_t cycle) {
  auto it = std::lower_bound(samples.begin(), samples.end(), cycle,
                             [](const T& s, std::uint64_t c) { return s.cycle() < c; });
  if (it == samples.end() || it->cycle() != cycle) return -1;
  return static_cast<long>(it - samples.begin());
}

template <typename T>
std::vector<T> read_sorted(const std::string& dir, const std::string& topic) {
  auto v = recording::read_all<T>(recording::topic_file(dir, topic));
  std::stable_sort(v.begin(), v.end(), [](const T& a, const T& b) { return a.cycle() < b.cycle(); });
  return v;
}

// The skin, F/T and ground truth of every cycle all three recorded, as
// gating features and labels.
Dataset load_dataset(const SvmArgs& a) {
  Dataset d;
  std::unique_ptr<gating::GatingFeatures> features;
  std::size_t n_taxels = 0;
  std::uint64_t multi = 0;
  for (std::size_t r = 0; r < a.recordings.size(); ++r) {
    const std::string& dir = a.recordings[r];
    const auto skin = read_sorted<msg::SkinActivation>(dir, a.skin_topic);
    const auto ft = read_sorted<msg::Wrench>(dir, a.ft_topic);
    const auto truth = read_sorted<msg::ContactTruth>(dir, a.truth_topic);
    const std::string skin_file = recording::topic_file(dir, a.skin_topic);
    if (skin.empty()) throw std::runtime_error("file " + skin_file + ": no samples");
    std::set<std::uint32_t> patches, sensors;
    for (const auto& s : skin) patches.insert(s.patch_id());
    for (const auto& w : ft) sensors.insert(w.sensor_id());
    if (patches.size() > 1 || sensors.size() > 1) {
      throw std::runtime_error(dir + ": several skin patches or F/T sensors on one topic; the gating "
                               "reads one of each (record them on topics of their own)");
    }
    if (features == nullptr) {
      n_taxels = skin.front().n_taxels();
      if (a.n_taxels > 0 && static_cast<std::size_t>(a.n_taxels) != n_taxels) {
        throw std::runtime_error("file " + skin_file + ": field 'n_taxels': expected " +
                                 std::to_string(a.n_taxels) + " (--n-taxels), got " + std::to_string(n_taxels));
      }
      if (n_taxels == 0 || n_taxels > msg::kMaxTaxels || static_cast<std::size_t>(a.n_regions) > n_taxels) {
        throw std::runtime_error("file " + skin_file + ": field 'n_taxels': expected 1.." +
                                 std::to_string(msg::kMaxTaxels) + " and at least --n-regions " +
                                 std::to_string(a.n_regions) + ", got " + std::to_string(n_taxels));
      }
      // The regions of skinwbc_gating_classifier (components/gating/gating_main.cc):
      // R equal bands of the patch.
      gating::GatingFeaturesConfig fc;
      fc.num_regions = a.n_regions;
      fc.region_of_taxel.resize(n_taxels);
      for (std::size_t i = 0; i < n_taxels; ++i)
        fc.region_of_taxel[i] = static_cast<int>(i * static_cast<std::size_t>(a.n_regions) / n_taxels);
      features = std::make_unique<gating::GatingFeatures>(fc);
      d.dim = features->size();
    }
    std::vector<double> act(n_taxels);
    std::uint64_t joined = 0, no_ft = 0, no_truth = 0, bad = 0, warming = 0;
    for (std::size_t k = 0; k < skin.size(); k += static_cast<std::size_t>(a.stride)) {
      const auto& s = skin[k];
      if (s.n_taxels() != n_taxels) {
        throw std::runtime_error("file " + skin_file + ": cycle " + std::to_string(s.cycle()) +
                                 ": field 'n_taxels': expected " + std::to_string(n_taxels) +
                                 " (as in the first sample), got " + std::to_string(s.n_taxels()));
      }
      const long iw = find_cycle(ft, s.cycle());
      const long it = find_cycle(truth, s.cycle());
      if (iw < 0) ++no_ft;
      if (it < 0) ++no_truth;
      if (iw < 0 || it < 0) continue;
      const auto& w = ft[static_cast<std::size_t>(iw)];
      const auto& t = truth[static_cast<std::size_t>(it)];
      // Skin calibrating or F/T taring: the gating answers "no expert"
      // without asking its classifier, so these are not training samples.
      if ((s.flags() & msg::kSkinCalibrating) != 0 || (w.flags() & msg::kWrenchTaring) != 0) {
        ++warming;
        continue;
      }
      for (std::size_t i = 0; i < n_taxels; ++i) act[i] = s.activation()[i];
      const double f[3] = {w.force()[0], w.force()[1], w.force()[2]};
      const double tq[3] = {w.torque()[0], w.torque()[1], w.torque()[2]};
      const double* x = nullptr;
      try {
        x = features->compute(act.data(), n_taxels, f, tq);
      } catch (const std::invalid_argument&) {  // NaN: the gating would reject it too
        ++bad;
        continue;
      }
      int label = gating::kNoContactLabel;
      const std::uint32_t mask = t.mask();
      if (mask != 0) {
        if (a.labels == "any") {
          label = 0;
        } else {
          label = __builtin_ctz(mask);  // the lowest obstacle touching
          if ((mask & (mask - 1)) != 0) ++multi;
        }
      }
      d.x.insert(d.x.end(), x, x + d.dim);
      d.label.push_back(label);
      d.block.push_back((static_cast<std::uint64_t>(r) << 40) | (s.cycle() / a.block));
      ++joined;
    }
    std::printf("  %s: %zu skin, %zu ft, %zu contact_truth samples -> %llu joined", dir.c_str(), skin.size(),
                ft.size(), truth.size(), static_cast<unsigned long long>(joined));
    if (no_ft + no_truth + bad + warming > 0) {
      std::printf(" (skipped: %llu calibrating/taring, %llu without ft, %llu without contact_truth, "
                  "%llu non-finite)",
                  static_cast<unsigned long long>(warming), static_cast<unsigned long long>(no_ft),
                  static_cast<unsigned long long>(no_truth), static_cast<unsigned long long>(bad));
    }
    std::printf("\n");
  }
  if (multi > 0) {
    std::printf("  %llu samples with several obstacles touching: labelled with the lowest one\n",
                static_cast<unsigned long long>(multi));
  }
  return d;
}

std::map<int, std::uint64_t> class_counts(const std::vector<int>& labels) {
  std::map<int, std::uint64_t> c;
  for (int l : labels) ++c[l];
  return c;
}

// The blocks of `rows` grouped by their most frequent class, each group in
// a fixed-seed random order (Fisher-Yates on mt19937_64, whose output the
// standard fixes: the same order on every platform).
std::map<int, std::vector<std::uint64_t>> shuffled_strata(const Dataset& d, const std::vector<std::size_t>& rows,
                                                          std::mt19937_64& rng) {
  std::map<std::uint64_t, std::map<int, std::uint64_t>> block_classes;
  for (std::size_t i : rows) ++block_classes[d.block[i]][d.label[i]];
  std::map<int, std::vector<std::uint64_t>> strata;
  for (const auto& [b, counts] : block_classes) {
    const auto top = std::max_element(counts.begin(), counts.end(),
                                      [](const auto& x, const auto& y) { return x.second < y.second; });
    strata[top->first].push_back(b);
  }
  for (auto& [label, blocks] : strata)
    for (std::size_t i = blocks.size(); i > 1; --i) std::swap(blocks[i - 1], blocks[rng() % i]);
  return strata;
}

Eigen::MatrixXd rows_matrix(const Dataset& d, const std::vector<std::size_t>& rows) {
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(d.dim));
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t c = 0; c < d.dim; ++c)
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = d.x[rows[r] * d.dim + c];
  return m;
}

std::vector<int> rows_labels(const Dataset& d, const std::vector<std::size_t>& rows) {
  std::vector<int> y;
  y.reserve(rows.size());
  for (std::size_t i : rows) y.push_back(d.label[i]);
  return y;
}

/// Per class: samples and correctly classified ones.
using ClassTally = std::map<int, std::pair<std::uint64_t, std::uint64_t>>;

void tally(gating::SvmGating& svm, const Dataset& d, const std::vector<std::size_t>& rows, ClassTally& t) {
  for (std::size_t i : rows) {
    auto& [n, right] = t[d.label[i]];
    ++n;
    if (svm.predict_label(&d.x[i * d.dim], d.dim) == d.label[i]) ++right;
  }
}

struct Scores {
  double accuracy = 0.0;
  double balanced = 0.0;  // mean recall over the classes: 1 / classes for a constant answer
  double majority = 0.0;  // accuracy of always answering the most frequent class
};

Scores scores(const ClassTally& t) {
  Scores s;
  std::uint64_t n = 0, right = 0, top = 0;
  for (const auto& [label, nr] : t) {
    n += nr.first;
    right += nr.second;
    top = std::max(top, nr.first);
    s.balanced += static_cast<double>(nr.second) / static_cast<double>(nr.first);
  }
  if (n == 0) return s;
  s.accuracy = static_cast<double>(right) / static_cast<double>(n);
  s.majority = static_cast<double>(top) / static_cast<double>(n);
  s.balanced /= static_cast<double>(t.size());
  return s;
}

gating::SvmOptions svm_options(const SvmArgs& a) {
  gating::SvmOptions opt;
  opt.C = a.C;
  opt.gamma = a.gamma;
  opt.kernel = a.kernel == "linear" ? gating::SvmKernel::kLinear : gating::SvmKernel::kRbf;
  opt.standardise = !a.no_standardise;
  opt.tolerance = a.tolerance;
  return opt;
}

// libsvm's recommended practice (a grid over C and gamma, scored by cross
// validation), with folds made of whole blocks of the training split only:
// the held-out blocks stay unseen until the final estimate. Scored by the
// balanced accuracy, so the rare contact class counts as much as the rest.
gating::SvmOptions grid_search(const SvmArgs& a, const Dataset& d, const std::vector<std::size_t>& train,
                               std::mt19937_64& rng) {
  constexpr int kFolds = 4;
  std::map<std::uint64_t, int> fold_of;
  int next = 0;
  for (const auto& [label, blocks] : shuffled_strata(d, train, rng))
    for (std::uint64_t b : blocks) fold_of[b] = next++ % kFolds;
  std::vector<std::vector<std::size_t>> fit(kFolds), check(kFolds);
  for (std::size_t i : train) {
    const int f = fold_of[d.block[i]];
    for (int k = 0; k < kFolds; ++k) (k == f ? check : fit)[static_cast<std::size_t>(k)].push_back(i);
  }
  const std::vector<double> Cs = {1.0, 10.0, 100.0};
  const std::vector<double> gammas = a.kernel == "linear" ? std::vector<double>{0.0}
                                                          : std::vector<double>{0.01, 0.1, 1.0, 10.0};
  std::printf("  grid search (%d-fold cross validation on the training blocks, balanced accuracy):\n", kFolds);
  const bool linear = a.kernel == "linear";
  std::printf("    %9s", linear ? "C" : "C \\ gamma");
  for (double g : gammas) {
    if (linear) std::printf(" %8s", "linear");
    else std::printf(" %8g", g);
  }
  std::printf("\n");
  gating::SvmOptions best = svm_options(a);
  double best_score = -1.0;
  for (double C : Cs) {
    std::printf("    %9g", C);
    for (double g : gammas) {
      gating::SvmOptions opt = svm_options(a);
      opt.C = C;
      opt.gamma = g;
      ClassTally t;
      for (int k = 0; k < kFolds; ++k) {
        const auto uk = static_cast<std::size_t>(k);
        const auto y = rows_labels(d, fit[uk]);
        if (check[uk].empty() || class_counts(y).size() < 2) continue;
        gating::SvmGating svm = gating::SvmGating::train(rows_matrix(d, fit[uk]), y, opt);
        tally(svm, d, check[uk], t);
      }
      const double score = scores(t).balanced;
      std::printf(" %8.4f", score);
      if (score > best_score) {
        best_score = score;
        best = opt;
      }
    }
    std::printf("\n");
  }
  if (linear) std::printf("  chosen: C %g\n", best.C);
  else std::printf("  chosen: C %g, gamma %g\n", best.C, best.gamma);
  return best;
}

int train_svm(const SvmArgs& a) {
  std::printf("skinwbc_train svm: %zu recording(s), %d region(s), labels '%s'\n", a.recordings.size(),
              a.n_regions, a.labels.c_str());
  const Dataset d = load_dataset(a);
  if (d.rows() < 2) throw std::runtime_error("fewer than 2 joined samples: nothing to train on");
  std::printf("  classes:");
  for (const auto& [l, n] : class_counts(d.label))
    std::printf(" %s %llu", class_name(l).c_str(), static_cast<unsigned long long>(n));
  std::printf("\n");

  // Split by blocks of cycles, stratified: the same share of the blocks of
  // each class (by their most frequent label) is held out, so a run with a
  // few contact episodes still tests on some of them.
  std::vector<std::size_t> all(d.rows());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
  std::mt19937_64 rng(a.seed);
  std::set<std::uint64_t> test_blocks;
  std::size_t n_blocks = 0;
  for (const auto& [label, blocks] : shuffled_strata(d, all, rng)) {
    n_blocks += blocks.size();
    auto n = static_cast<std::size_t>(std::llround(a.holdout * static_cast<double>(blocks.size())));
    if (a.holdout > 0.0 && n == 0 && blocks.size() > 1) n = 1;  // test every class seen twice
    if (n >= blocks.size()) n = blocks.size() - 1;               // and train on every class
    test_blocks.insert(blocks.begin(), blocks.begin() + static_cast<long>(n));
  }
  std::vector<std::size_t> train_rows, test_rows;
  for (std::size_t i = 0; i < d.rows(); ++i) (test_blocks.count(d.block[i]) ? test_rows : train_rows).push_back(i);
  const std::vector<int> y_train = rows_labels(d, train_rows);
  std::printf("  split: %zu blocks of %llu cycles, %zu held out (stratified, seed %llu): %zu training, "
              "%zu held-out samples\n",
              n_blocks, static_cast<unsigned long long>(a.block), test_blocks.size(),
              static_cast<unsigned long long>(a.seed), train_rows.size(), test_rows.size());
  if (class_counts(y_train).size() < 2) {
    throw std::runtime_error("the training samples hold only '" + class_name(y_train.empty() ? -1 : y_train[0]) +
                             "': record runs where the forearm touches and leaves the obstacle "
                             "(contact_truth mask set on some cycles, not on others)");
  }

  const gating::SvmOptions opt = a.search ? grid_search(a, d, train_rows, rng) : svm_options(a);
  const auto t0 = std::chrono::steady_clock::now();
  gating::SvmGating svm = gating::SvmGating::train(rows_matrix(d, train_rows), y_train, opt);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  ClassTally on_train, on_test;
  tally(svm, d, train_rows, on_train);
  const Scores tr = scores(on_train);
  std::printf("  training accuracy %.4f (%zu samples; %zu support vectors, %.2f s)\n", tr.accuracy,
              train_rows.size(), svm.num_support_vectors(), seconds);
  if (!test_rows.empty()) {
    tally(svm, d, test_rows, on_test);
    const Scores te = scores(on_test);
    std::printf("  held-out accuracy %.4f (%zu samples; majority class %.4f), balanced accuracy %.4f\n",
                te.accuracy, test_rows.size(), te.majority, te.balanced);
    std::printf("  held-out recall:");
    for (const auto& [l, nr] : on_test) {
      std::printf(" %s %.4f (%llu)", class_name(l).c_str(),
                  static_cast<double>(nr.second) / static_cast<double>(nr.first),
                  static_cast<unsigned long long>(nr.first));
    }
    std::printf("\n");
    if (on_test.size() < 2) std::printf("  warning: the held-out samples hold one class only\n");
  } else {
    std::printf("  held-out accuracy n/a (--holdout 0)\n");
  }
  svm.save(a.out);
  std::printf("  model: %zu features, %zu expert(s) -> %s (skinwbc_gating_classifier mode=svm n_regions=%d)\n",
              svm.num_features(), svm.num_experts(), a.out.c_str(), a.n_regions);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("skinwbc model training: GP contact experts from a CSV table, the SVM gating "
               "network from recordings");
  app.require_subcommand(1);

  GpArgs g;
  auto* gp_cmd = app.add_subcommand(
      "gp", "train a GP contact expert (or ID model) from a CSV table or from recordings");
  auto* csv_opt = gp_cmd->add_option("--csv", g.csv, "training table (header line, then numbers)")
                      ->check(CLI::ExistingFile);
  gp_cmd->add_option("--inputs", g.inputs, "with --csv: input columns, comma separated");
  gp_cmd->add_option("--outputs", g.outputs, "with --csv: output columns, comma separated");
  auto* rec_opt = gp_cmd->add_option("--recording", g.recordings,
                                     "run directory written by skinwbc_record (repeatable)")
                      ->check(CLI::ExistingDirectory);
  csv_opt->excludes(rec_opt);
  gp_cmd->add_option("--target", g.target,
                     "with --recording: contact ([q, F] -> u - tau_ID where the gating selects "
                     "--expert) or id ([q, qd, qdd] -> u, contact-free runs)")
      ->capture_default_str()
      ->check(CLI::IsMember({"contact", "id"}));
  gp_cmd->add_option("--expert", g.expert, "with --target contact: the expert's bit in the experts mask")
      ->capture_default_str()
      ->check(CLI::Range(0, 31));
  gp_cmd->add_option("--stride", g.stride, "with --target contact: keep every n-th selected cycle")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  gp_cmd->add_option("--max-samples", g.max_samples, "rows kept per recording (evenly thinned)")
      ->capture_default_str()
      ->check(CLI::Range(10, 100000));
  gp_cmd->add_option("--terms-topic", g.terms_topic, "ControlTerms topic (the optimizer's)")->capture_default_str();
  gp_cmd->add_option("--ft-topic", g.ft_topic, "Wrench topic (the F/T reader's)")->capture_default_str();
  gp_cmd->add_option("--experts-topic", g.experts_topic, "ExpertActivation topic (the gating's)")
      ->capture_default_str();
  gp_cmd->footer("\nExamples:\n  skinwbc_train gp --recording runs/bottle_01 --target contact --out expert0.gp\n"
                 "  skinwbc_train gp --recording runs/free_01 --target id --out id.gp\n"
                 "  skinwbc_train gp --csv data.csv --inputs q0,q1,q2,q3,fx,fy,fz --outputs t0,t1,t2,t3 "
                 "--out expert0.gp\n(docs/RECORDING.md)");
  gp_cmd->add_option("--out", g.out, "model file to write")->required();
  gp_cmd->add_option("--restarts", g.restarts, "random restarts of L-BFGS")->check(CLI::Range(0, 100));
  gp_cmd->add_option("--max-iterations", g.max_iterations, "L-BFGS iterations per start")
      ->check(CLI::Range(1, 100000));
  gp_cmd->add_option("--seed", g.seed, "seed of the restarts");

  SvmArgs s;
  auto* svm_cmd = app.add_subcommand(
      "svm", "train the SVM gating network from recordings (skin, ft and contact_truth topics)");
  svm_cmd->add_option("--recording", s.recordings, "run directory written by skinwbc_record (repeatable)")
      ->required()
      ->check(CLI::ExistingDirectory);
  svm_cmd->add_option("--out", s.out, "gating model file to write")->required();
  svm_cmd->add_option("--n-regions", s.n_regions, "skin regions R, as the gating's n_regions: 2R+2 features")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  svm_cmd->add_option("--n-taxels", s.n_taxels, "taxels per skin sample, as the gating's n_taxels (0: as recorded)")
      ->capture_default_str()
      ->check(CLI::Range(0, static_cast<int>(msg::kMaxTaxels)));
  svm_cmd->add_option("--labels", s.labels,
                      "any: any contact is expert 0; obstacle: obstacle i is expert i")
      ->capture_default_str()
      ->check(CLI::IsMember({"any", "obstacle"}));
  auto* c_opt = svm_cmd->add_option("--C", s.C, "C-SVC penalty (given: no grid search)")
                   ->capture_default_str()
                   ->check(CLI::PositiveNumber);
  auto* gamma_opt = svm_cmd->add_option("--gamma", s.gamma, "RBF width in standardised units, 0: 1 / features "
                                                            "(given: no grid search)")
                        ->capture_default_str()
                        ->check(CLI::NonNegativeNumber);
  bool no_search = false;
  svm_cmd->add_option("--kernel", s.kernel, "rbf or linear")->capture_default_str()->check(CLI::IsMember({"rbf", "linear"}));
  svm_cmd->add_flag("--no-standardise", s.no_standardise, "train on raw features");
  svm_cmd->add_flag("--no-search", no_search,
                    "train with --C and --gamma as they are, without the grid search that picks them by "
                    "cross validation on the training blocks (the default)");
  svm_cmd->add_option("--tolerance", s.tolerance, "libsvm stopping tolerance")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  svm_cmd->add_option("--holdout", s.holdout, "share of the cycle blocks held out for testing")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.9));
  svm_cmd->add_option("--block", s.block, "cycles per block of the split")->capture_default_str()->check(CLI::Range(1, 1000000000));
  svm_cmd->add_option("--seed", s.seed, "seed of the split")->capture_default_str();
  svm_cmd->add_option("--stride", s.stride, "use every n-th skin sample")->capture_default_str()->check(CLI::Range(1, 100000));
  svm_cmd->add_option("--skin-topic", s.skin_topic, "SkinActivation topic")->capture_default_str();
  svm_cmd->add_option("--ft-topic", s.ft_topic, "Wrench topic (the F/T reader's)")->capture_default_str();
  svm_cmd->add_option("--truth-topic", s.truth_topic, "ContactTruth topic")->capture_default_str();
  svm_cmd->footer("\nExample:\n  skinwbc_train svm --recording runs/bottle_01 --out gating.svm --n-regions 4\n"
                  "then: skinwbc_gating_classifier with mode=svm model=gating.svm n_regions=4\n"
                  "(docs/RECORDING.md)");
  CLI11_PARSE(app, argc, argv);
  s.search = !no_search && c_opt->count() == 0 && gamma_opt->count() == 0;
  if (gp_cmd->parsed() && csv_opt->count() == 0 && rec_opt->count() == 0) {
    std::fprintf(stderr, "skinwbc_train gp: give --csv FILE or --recording DIR\n");
    return 2;
  }

  try {
    if (gp_cmd->parsed()) return train_gp(g);
    return train_svm(s);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinwbc_train: %s\n", e.what());
    return 2;
  }
}
