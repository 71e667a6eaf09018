#include "components/gating/gating.h"
#include "tests/support/alloc_counter.h"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

// AllocationGuard counts operator new only. libsvm (C) and Eigen allocate
// with malloc directly, so this test binary also counts malloc/calloc/realloc
// of the current thread by interposing them over glibc's (the real work is
// done by glibc's exported __libc_* entry points).
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define SKINWBC_COUNT_MALLOC 1
namespace {
thread_local std::size_t t_mallocs = 0;
}
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* malloc(std::size_t n) noexcept {
  ++t_mallocs;
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t s) noexcept {
  ++t_mallocs;
  return __libc_calloc(n, s);
}
void* realloc(void* p, std::size_t n) noexcept {
  ++t_mallocs;
  return __libc_realloc(p, n);
}
}
#endif

namespace skinwbc::gating {
namespace {

/// Counts both operator new (AllocationGuard) and, where available, malloc.
class AnyAllocationGuard {
 public:
#ifdef SKINWBC_COUNT_MALLOC
  AnyAllocationGuard() : start_(t_mallocs) {}
  std::size_t mallocs() const { return t_mallocs - start_; }
#else
  std::size_t mallocs() const { return 0; }
#endif
  std::size_t news() const { return guard_.count(); }

 private:
#ifdef SKINWBC_COUNT_MALLOC
  std::size_t start_;
#endif
  test::AllocationGuard guard_;
};

std::string temp_path(const std::string& name) { return ::testing::TempDir() + "gating_test_" + name; }

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_file(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

template <typename Fn>
std::string runtime_error_of(Fn&& fn) {
  try {
    fn();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no std::runtime_error thrown)";
}

// ---------------------------------------------------------------------------
// GatingFeatures
// ---------------------------------------------------------------------------

// 12 taxels in 3 regions of 4; taxel 11 is dead (ignored).
GatingFeaturesConfig patch_config(bool include_q) {
  GatingFeaturesConfig c;
  c.region_of_taxel = {0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, -1};
  c.num_regions = 3;
  c.include_q = include_q;
  c.num_joints = include_q ? 2 : 0;
  return c;
}

TEST(GatingFeaturesTest, LayoutSumsMaxesAndWrenchNorms) {
  GatingFeatures f(patch_config(true));
  ASSERT_EQ(f.size(), 2u * 3 + 2 + 2);
  const double s[12] = {0.1, 0.2, 0.3, 0.4, 1.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 99.0};
  const double force[3] = {3.0, 4.0, 0.0};
  const double torque[3] = {0.0, 0.0, -2.0};
  const double q[2] = {0.25, -0.5};
  const double* x = f.compute(s, 12, force, torque, q, 2);
  EXPECT_EQ(x, f.data());
  EXPECT_NEAR(x[f.sum_index(0)], 1.0, 1e-15);
  EXPECT_NEAR(x[f.sum_index(1)], 1.5, 1e-15);
  EXPECT_EQ(x[f.sum_index(2)], 0.0);  // dead taxel 11 (99) is ignored
  EXPECT_EQ(x[f.max_index(0)], 0.4);
  EXPECT_EQ(x[f.max_index(1)], 1.0);
  EXPECT_EQ(x[f.max_index(2)], 0.0);
  EXPECT_EQ(x[f.force_index()], 5.0);
  EXPECT_EQ(x[f.torque_index()], 2.0);
  EXPECT_EQ(x[f.q_index(0)], 0.25);
  EXPECT_EQ(x[f.q_index(1)], -0.5);

  GatingFeatures no_q(patch_config(false));
  EXPECT_EQ(no_q.size(), 8u);
}

TEST(GatingFeaturesTest, RejectsBadConfigAndInputs) {
  auto c = patch_config(false);
  c.region_of_taxel[3] = 3;
  EXPECT_THROW(GatingFeatures{c}, std::invalid_argument);
  c = patch_config(false);
  c.region_of_taxel = {0, 0, 1, 1};  // region 2 empty
  try {
    GatingFeatures g(c);
    ADD_FAILURE() << "empty region accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("region 2"), std::string::npos) << e.what();
  }

  GatingFeatures f(patch_config(true));
  const double s[12] = {};
  const double w[3] = {};
  const double q[2] = {};
  try {
    f.compute(s, 11, w, w, q, 2);
    ADD_FAILURE() << "wrong taxel count accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("11 taxels, expected 12"), std::string::npos) << e.what();
  }
  EXPECT_THROW(f.compute(s, 12, w, w, q, 1), std::invalid_argument);
  double bad[12] = {};
  bad[4] = std::nan("");
  EXPECT_THROW(f.compute(bad, 12, w, w, q, 2), std::invalid_argument);
}

// ---------------------------------------------------------------------------
// ThresholdGating
// ---------------------------------------------------------------------------

// Features [a_0, a_1, unused]; expert j watches feature j.
ThresholdGating make_threshold(int min_on, int min_off) {
  ThresholdGatingConfig c;
  c.num_features = 3;
  for (std::size_t j = 0; j < 2; ++j) {
    ExpertThreshold e;
    e.feature_indices = {j};
    e.on_threshold = 1.0;
    e.off_threshold = 0.5;
    e.min_on_frames = min_on;
    e.min_off_frames = min_off;
    c.experts.push_back(e);
  }
  return ThresholdGating(c);
}

std::uint32_t step(ThresholdGating& g, double a0, double a1 = 0.0) {
  const double x[3] = {a0, a1, 0.0};
  return g.classify(x, 3);
}

TEST(ThresholdGatingTest, HysteresisOnAfterMinOnFramesOffAfterMinOffFrames) {
  ThresholdGating g = make_threshold(/*min_on=*/3, /*min_off=*/4);
  EXPECT_EQ(g.num_experts(), 2u);
  EXPECT_EQ(step(g, 0.0), 0u);
  EXPECT_EQ(step(g, 2.0), 0u);  // 1 frame above
  EXPECT_EQ(step(g, 2.0), 0u);  // 2 frames above
  EXPECT_EQ(step(g, 2.0), 1u);  // 3rd consecutive frame: on
  EXPECT_EQ(step(g, 0.7), 1u);  // inside the band: stays on
  // Brief dip below off_threshold (3 < min_off_frames = 4): stays on.
  for (int i = 0; i < 3; ++i) EXPECT_EQ(step(g, 0.1), 1u) << "dip frame " << i;
  EXPECT_EQ(step(g, 0.7), 1u);  // band value ends the off-run
  for (int i = 0; i < 3; ++i) EXPECT_EQ(step(g, 0.1), 1u) << "second dip frame " << i;
  EXPECT_EQ(step(g, 0.1), 0u);  // 4th consecutive frame below: off
  // Inside the band after switching off: stays off (hysteresis).
  for (int i = 0; i < 10; ++i) EXPECT_EQ(step(g, 0.9), 0u);
  // Exactly on the threshold is not "exceeds".
  for (int i = 0; i < 10; ++i) EXPECT_EQ(step(g, 1.0), 0u);
  EXPECT_EQ(g.active(), 0u);
}

TEST(ThresholdGatingTest, SpikesShorterThanMinOnFramesNeverActivate) {
  ThresholdGating g = make_threshold(/*min_on=*/4, /*min_off=*/2);
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> len(1, 3), gap(1, 5);
  std::uniform_real_distribution<double> high(1.01, 50.0), low(-0.1, 1.0);
  for (int burst = 0; burst < 500; ++burst) {
    for (int i = len(rng); i > 0; --i) ASSERT_EQ(step(g, high(rng), high(rng)), 0u) << "burst " << burst;
    for (int i = gap(rng); i > 0; --i) ASSERT_EQ(step(g, low(rng), low(rng)), 0u) << "burst " << burst;
  }
  // A run of exactly min_on_frames does activate (the test can fail).
  for (int i = 0; i < 3; ++i) EXPECT_EQ(step(g, 5.0), 0u);
  EXPECT_EQ(step(g, 5.0), 1u);
}

TEST(ThresholdGatingTest, ExpertsAreIndependentAndPerExpertConfigured) {
  ThresholdGatingConfig c;
  c.num_features = 3;
  ExpertThreshold fast{{0}, 1.0, 0.5, 1, 1};
  ExpertThreshold slow{{1, 2}, 1.0, 0.5, 3, 1};  // sums two features
  c.experts = {fast, slow};
  ThresholdGating g(c);
  const double x1[3] = {2.0, 0.6, 0.6};  // expert 0 on at once; expert 1 sum 1.2 > 1
  EXPECT_EQ(g.classify(x1, 3), 1u);
  EXPECT_EQ(g.classify(x1, 3), 1u);
  EXPECT_EQ(g.classify(x1, 3), 3u);
  const double x2[3] = {0.0, 0.6, 0.6};
  EXPECT_EQ(g.classify(x2, 3), 2u);  // expert 0 off after one frame, expert 1 holds
  g.reset();
  EXPECT_EQ(g.active(), 0u);
  EXPECT_THROW(g.classify(x2, 2), std::invalid_argument);
}

TEST(ThresholdGatingTest, RejectsBadConfig) {
  ThresholdGatingConfig c;
  c.num_features = 3;
  c.experts = {ExpertThreshold{{0}, 0.5, 1.0, 1, 1}};  // off > on
  EXPECT_THROW(ThresholdGating{c}, std::invalid_argument);
  c.experts = {ExpertThreshold{{3}, 1.0, 0.5, 1, 1}};  // index out of range
  EXPECT_THROW(ThresholdGating{c}, std::invalid_argument);
  c.experts = {ExpertThreshold{{0}, 1.0, 0.5, 0, 1}};  // min_on_frames 0
  try {
    ThresholdGating g(c);
    ADD_FAILURE() << "min_on_frames 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("experts[0].min_on_frames"), std::string::npos) << e.what();
  }
  c.experts.assign(33, ExpertThreshold{{0}, 1.0, 0.5, 1, 1});
  EXPECT_THROW(ThresholdGating{c}, std::invalid_argument);
}

// ---------------------------------------------------------------------------
// Synthetic contact data: presses on region 0 (expert 0), region 1
// (expert 1), or no contact with skin noise and spurious spikes.
// ---------------------------------------------------------------------------

struct Dataset {
  Eigen::MatrixXd x;
  std::vector<int> labels;
};

Dataset make_dataset(std::uint64_t seed, int per_class) {
  GatingFeatures f(patch_config(true));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.03), wrench_noise(0.0, 0.3);
  std::uniform_real_distribution<double> amp(0.5, 2.0), shape(0.3, 1.0), spike(0.3, 0.8),
      unit(0.0, 1.0), qd(-1.0, 1.0);
  std::uniform_int_distribution<int> taxel(0, 11);
  Dataset d;
  d.x.resize(3 * per_class, static_cast<Eigen::Index>(f.size()));
  int row = 0;
  for (int i = 0; i < per_class; ++i) {
    for (int label : {kNoContactLabel, 0, 1}) {
      double s[12];
      for (double& v : s) v = std::abs(noise(rng));
      if (unit(rng) < 0.1) s[taxel(rng)] += spike(rng);  // iCub-like false firing
      double force[3] = {wrench_noise(rng), wrench_noise(rng), wrench_noise(rng)};
      if (label >= 0) {
        const double a = amp(rng);
        for (int t = 0; t < 12; ++t)
          if (t / 4 == label) s[t] += a * shape(rng);
        force[2] += 3.0 * a;
      }
      const double torque[3] = {0.1 * force[0] + noise(rng), 0.1 * force[1] + noise(rng),
                                0.05 * force[2] + noise(rng)};
      const double q[2] = {qd(rng), qd(rng)};
      const double* x = f.compute(s, 12, force, torque, q, 2);
      for (std::size_t k = 0; k < f.size(); ++k) d.x(row, static_cast<Eigen::Index>(k)) = x[k];
      d.labels.push_back(label);
      ++row;
    }
  }
  return d;
}

std::uint32_t mask_of(int label) { return label < 0 ? 0u : std::uint32_t{1} << label; }

class SvmGatingTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    train_ = new Dataset(make_dataset(11, 150));
    test_ = new Dataset(make_dataset(12, 100));
    SvmOptions o;
    o.C = 10.0;
    model_ = new SvmGating(SvmGating::train(train_->x, train_->labels, o));
  }
  static void TearDownTestSuite() {
    delete model_;
    delete train_;
    delete test_;
  }
  static std::vector<std::uint32_t> predict_all(SvmGating& m, const Dataset& d) {
    std::vector<std::uint32_t> out;
    for (Eigen::Index i = 0; i < d.x.rows(); ++i) {
      const Eigen::RowVectorXd r = d.x.row(i);
      out.push_back(m.classify(r.data(), static_cast<std::size_t>(r.size())));
    }
    return out;
  }
  static Dataset* train_;
  static Dataset* test_;
  static SvmGating* model_;
};
Dataset* SvmGatingTest::train_ = nullptr;
Dataset* SvmGatingTest::test_ = nullptr;
SvmGating* SvmGatingTest::model_ = nullptr;

TEST_F(SvmGatingTest, HeldOutAccuracyAbove95Percent) {
  EXPECT_EQ(model_->num_experts(), 2u);
  EXPECT_EQ(model_->num_classes(), 3);
  EXPECT_EQ(model_->num_features(), 10u);
  const auto pred = predict_all(*model_, *test_);
  int correct = 0;
  for (std::size_t i = 0; i < pred.size(); ++i) correct += pred[i] == mask_of(test_->labels[i]);
  const double acc = static_cast<double>(correct) / static_cast<double>(pred.size());
  RecordProperty("held_out_accuracy", std::to_string(acc));
  RecordProperty("support_vectors", std::to_string(model_->num_support_vectors()));
  EXPECT_GT(acc, 0.95) << correct << " / " << pred.size();
}

TEST_F(SvmGatingTest, AllocationFreeDecisionMatchesLibsvmPredict) {
  for (Eigen::Index i = 0; i < test_->x.rows(); ++i) {
    const Eigen::RowVectorXd r = test_->x.row(i);
    const int ours = model_->predict_label(r.data(), 10);
    const int libsvm = model_->classify_libsvm(r.data(), 10);
    ASSERT_EQ(ours, libsvm) << "row " << i;
  }
}

TEST_F(SvmGatingTest, SaveLoadRoundTripGivesIdenticalPredictions) {
  const std::string path = temp_path("roundtrip.gating");
  model_->save(path);
  EXPECT_EQ(read_file(path).rfind("skinwbc-gating 1\n", 0), 0u);
  SvmGating loaded = SvmGating::load(path, 10);
  EXPECT_EQ(loaded.num_experts(), model_->num_experts());
  EXPECT_EQ(loaded.num_support_vectors(), model_->num_support_vectors());
  EXPECT_EQ(predict_all(loaded, *test_), predict_all(*model_, *test_));
  EXPECT_EQ(predict_all(loaded, *train_), predict_all(*model_, *train_));
  // Saving the loaded model reproduces the file byte for byte.
  const std::string again = temp_path("roundtrip2.gating");
  loaded.save(again);
  EXPECT_EQ(read_file(again), read_file(path));
  // The loaded (moved) model still works through libsvm as well.
  const Eigen::RowVectorXd r = test_->x.row(0);
  EXPECT_EQ(loaded.classify_libsvm(r.data(), 10), model_->classify_libsvm(r.data(), 10));
  std::remove(path.c_str());
  std::remove(again.c_str());
}

TEST_F(SvmGatingTest, LoadRejectsWrongFeatureCountVersionAndCorruptFiles) {
  const std::string path = temp_path("errors.gating");
  model_->save(path);
  const std::string good = read_file(path);

  std::string msg = runtime_error_of([&] { SvmGating::load(path, 9); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("10 features, expected 9"), std::string::npos) << msg;

  std::string text = good;
  text.replace(0, std::string("skinwbc-gating 1").size(), "skinwbc-gating 2");
  write_file(path, text);
  msg = runtime_error_of([&] { SvmGating::load(path, 10); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("version 2"), std::string::npos) << msg;

  write_file(path, "skinwbc-gp 1\n");
  msg = runtime_error_of([&] { SvmGating::load(path, 10); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("not a gating model file"), std::string::npos) << msg;

  write_file(path, good.substr(0, good.size() / 2));  // truncated
  msg = runtime_error_of([&] { SvmGating::load(path, 10); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("line"), std::string::npos) << msg;

  text = good;
  const auto gamma_at = text.find("gamma ");
  text.replace(gamma_at, text.find('\n', gamma_at) - gamma_at, "gamma abc");
  write_file(path, text);
  msg = runtime_error_of([&] { SvmGating::load(path, 10); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("'abc' is not a finite number"), std::string::npos) << msg;

  text = good;
  const auto sv_at = text.find("support_vectors ");
  text.replace(sv_at, text.find('\n', sv_at) - sv_at, "support_vectors 3");
  write_file(path, text);
  msg = runtime_error_of([&] { SvmGating::load(path, 10); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("'nsv' sums to"), std::string::npos) << msg;

  std::remove(path.c_str());
  msg = runtime_error_of([&] { SvmGating::load(path, 10); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("cannot open"), std::string::npos) << msg;
}

TEST_F(SvmGatingTest, ClassifyRejectsWrongSize) {
  const double x[9] = {};
  EXPECT_THROW(model_->classify(x, 9), std::invalid_argument);
}

TEST(SvmGatingTrainTest, RejectsBadInput) {
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(6, 2);
  EXPECT_THROW(SvmGating::train(x, {0, 0, 0, 0, 0}), std::invalid_argument);       // size
  EXPECT_THROW(SvmGating::train(x, {0, 0, 0, 0, 0, 0}), std::invalid_argument);    // one class
  EXPECT_THROW(SvmGating::train(x, {0, 1, -2, 0, 1, 0}), std::invalid_argument);   // label -2
  EXPECT_THROW(SvmGating::train(x, {0, 1, 32, 0, 1, 0}), std::invalid_argument);   // label 32
  SvmOptions o;
  o.C = 0.0;
  EXPECT_THROW(SvmGating::train(x, {0, 1, 0, 1, 0, 1}, o), std::invalid_argument);
  x(2, 1) = std::nan("");
  EXPECT_THROW(SvmGating::train(x, {0, 1, 0, 1, 0, 1}), std::invalid_argument);
}

// ---------------------------------------------------------------------------
// Real-time: nothing allocates per cycle.
// ---------------------------------------------------------------------------

TEST(GatingRealtimeTest, FeaturesAndThresholdGatingAllocateNothingPerCycle) {
  GatingFeatures f(patch_config(true));
  ThresholdGatingConfig c;
  c.num_features = f.size();
  for (int r = 0; r < 3; ++r) c.experts.push_back(ExpertThreshold{{f.sum_index(r)}, 1.0, 0.5, 3, 5});
  ThresholdGating g(c);
  double s[12] = {};
  const double force[3] = {0.0, 0.0, 4.0}, torque[3] = {0.1, 0.0, 0.0}, q[2] = {0.1, 0.2};
  std::uint32_t seen = 0;
  AnyAllocationGuard guard;
  for (int k = 0; k < 5000; ++k) {
    for (int t = 0; t < 12; ++t) s[t] = ((k / 50 + t / 4) % 3 == 0) ? 0.8 : 0.01;
    const double* x = f.compute(s, 12, force, torque, q, 2);
    seen |= g.classify(x, f.size());
  }
  EXPECT_EQ(guard.news(), 0u);
  EXPECT_EQ(guard.mallocs(), 0u);
  EXPECT_EQ(seen, 7u);  // every expert switched on at some point: the loop did work
}

TEST_F(SvmGatingTest, ClassifyAllocatesNothingPerCall) {
  std::vector<double> x(10);
  std::uint32_t seen = 0;
  const Eigen::Index rows = test_->x.rows();
  AnyAllocationGuard guard;
  for (Eigen::Index i = 0; i < rows; ++i) {
    for (Eigen::Index d = 0; d < 10; ++d) x[static_cast<std::size_t>(d)] = test_->x(i, d);
    seen |= model_->classify(x.data(), x.size());
  }
  EXPECT_EQ(guard.news(), 0u);
  EXPECT_EQ(guard.mallocs(), 0u);
  EXPECT_EQ(seen, 3u);
}

// Documents (does not assert) what libsvm's own svm_predict does: it
// malloc()s its work arrays on every call, which is why classify() does not
// use it.
TEST_F(SvmGatingTest, ReportsLibsvmPredictAllocations) {
  const Eigen::RowVectorXd r = test_->x.row(0);
  AnyAllocationGuard guard;
  for (int i = 0; i < 10; ++i) model_->classify_libsvm(r.data(), 10);
#ifdef SKINWBC_COUNT_MALLOC
  RecordProperty("svm_predict_mallocs_per_call", std::to_string(guard.mallocs() / 10));
  std::printf("[ info     ] libsvm svm_predict: %zu malloc calls per prediction\n", guard.mallocs() / 10);
#else
  GTEST_SKIP() << "malloc counting unavailable in this build";
#endif
}

}  // namespace
}  // namespace skinwbc::gating
