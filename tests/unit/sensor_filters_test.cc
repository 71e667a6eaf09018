#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "components/sensors/ft_filter.h"
#include "components/sensors/skin_filter.h"
#include "tests/support/alloc_counter.h"

using skinwbc::sensors::FtFilter;
using skinwbc::sensors::FtFilterParams;
using skinwbc::sensors::FtVerdict;
using skinwbc::sensors::SkinFilter;
using skinwbc::sensors::SkinFilterParams;
using skinwbc::sensors::SkinVerdict;
using skinwbc::sensors::Wrench;

namespace {

constexpr std::size_t kTaxels = 384;  // iCub forearm patch (Calandra sec. IV-A)
constexpr double kSkinDt = 0.02;      // 50 Hz skin frames
constexpr int kRestLevel = 30;        // raw counts at rest

/// Raw frame generator: rest level + offset + uniform integer noise in [−2, 2].
class FrameMaker {
 public:
  explicit FrameMaker(std::uint32_t seed) : rng_(seed), noise_(-2, 2) {}
  void fill(std::vector<std::uint8_t>& f, double offset) {
    f.resize(kTaxels);
    for (auto& v : f) {
      const double x = std::round(kRestLevel + offset) + noise_(rng_);
      v = static_cast<std::uint8_t>(std::clamp(x, 0.0, 255.0));
    }
  }
  std::mt19937& rng() { return rng_; }

 private:
  std::mt19937 rng_;
  std::uniform_int_distribution<int> noise_;
};

/// Feeds calibration frames until the filter is calibrated.
void calibrate(SkinFilter& filter, FrameMaker& maker) {
  std::vector<std::uint8_t> f;
  for (int k = 0; k < filter.params().calibration_frames; ++k) {
    maker.fill(f, 0.0);
    ASSERT_EQ(filter.update(f.data(), f.size(), kSkinDt), SkinVerdict::kCalibrating);
  }
  ASSERT_TRUE(filter.calibrated());
}

/// 4-connected neighbours of a 24 x 16 grid (384 taxels).
std::vector<std::vector<int>> grid_neighbours() {
  constexpr int kCols = 24, kRows = 16;
  std::vector<std::vector<int>> nb(kTaxels);
  for (int r = 0; r < kRows; ++r) {
    for (int c = 0; c < kCols; ++c) {
      auto& v = nb[static_cast<std::size_t>(r * kCols + c)];
      if (c > 0) v.push_back(r * kCols + c - 1);
      if (c + 1 < kCols) v.push_back(r * kCols + c + 1);
      if (r > 0) v.push_back((r - 1) * kCols + c);
      if (r + 1 < kRows) v.push_back((r + 1) * kCols + c);
    }
  }
  return nb;
}

template <typename Params, typename Make>
void expect_throw_naming(const Params& p, Make make, const std::string& field) {
  try {
    make(p);
    ADD_FAILURE() << "expected std::invalid_argument naming " << field;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("expected"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("got"), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------- skin ----

TEST(SkinFilter, ParamsValidationNamesTheField) {
  auto make = [](const SkinFilterParams& p) { SkinFilter f(kTaxels, p); };
  SkinFilterParams p;
  p.calibration_frames = 0;
  expect_throw_naming(p, make, "calibration_frames");
  p = {};
  p.baseline_time_constant_s = -1.0;
  expect_throw_naming(p, make, "baseline_time_constant_s");
  p = {};
  p.contact_threshold = std::numeric_limits<double>::quiet_NaN();
  expect_throw_naming(p, make, "contact_threshold");
  p = {};
  p.min_persistence = 0;
  expect_throw_naming(p, make, "min_persistence");
  p = {};
  p.deadband = -0.5;
  expect_throw_naming(p, make, "deadband");
  p = {};
  p.full_scale = p.deadband;
  expect_throw_naming(p, make, "full_scale");
  EXPECT_THROW(SkinFilter(0, SkinFilterParams{}), std::invalid_argument);
}

TEST(SkinFilter, NeighbourListValidated) {
  auto nb = grid_neighbours();
  EXPECT_NO_THROW(SkinFilter(kTaxels, {}, nb));
  nb.pop_back();
  EXPECT_THROW(SkinFilter(kTaxels, {}, nb), std::invalid_argument);
  nb = grid_neighbours();
  nb[3].push_back(static_cast<int>(kTaxels));
  EXPECT_THROW(SkinFilter(kTaxels, {}, nb), std::invalid_argument);
  nb = grid_neighbours();
  nb[5].push_back(5);
  EXPECT_THROW(SkinFilter(kTaxels, {}, nb), std::invalid_argument);
}

TEST(SkinFilter, CalibrationMedianIgnoresSpikes) {
  SkinFilterParams p;
  p.calibration_frames = 5;
  SkinFilter filter(kTaxels, p);
  std::vector<std::uint8_t> f(kTaxels, 40);
  for (int k = 0; k < 5; ++k) {
    f[7] = (k == 2) ? 255 : 40;  // one spike on taxel 7
    f[8] = static_cast<std::uint8_t>(10 + k);  // 10 11 12 13 14 -> median 12
    EXPECT_EQ(filter.update(f.data(), f.size(), kSkinDt), SkinVerdict::kCalibrating);
  }
  ASSERT_TRUE(filter.calibrated());
  EXPECT_EQ(filter.baseline()[0], 40.0);
  EXPECT_EQ(filter.baseline()[7], 40.0);
  EXPECT_EQ(filter.baseline()[8], 12.0);
}

// +20 counts over 30 s with no contact is drift, not touch.
void run_drift(SkinFilter& filter, std::size_t* max_active, double* max_activation) {
  FrameMaker maker(7);
  calibrate(filter, maker);
  std::vector<std::uint8_t> f;
  const int frames = static_cast<int>(30.0 / kSkinDt);
  *max_active = 0;
  *max_activation = 0.0;
  for (int k = 1; k <= frames; ++k) {
    maker.fill(f, 20.0 * k / frames);
    ASSERT_EQ(filter.update(f.data(), f.size(), kSkinDt), SkinVerdict::kOk);
    *max_active = std::max(*max_active, filter.summary().active);
    *max_activation = std::max(*max_activation, filter.summary().max);
  }
}

TEST(SkinFilter, SlowDriftGivesNoActivation) {
  SkinFilter filter(kTaxels, SkinFilterParams{});
  std::size_t max_active = 0;
  double max_activation = 0.0;
  run_drift(filter, &max_active, &max_activation);
  EXPECT_EQ(max_active, 0u);
  EXPECT_LT(max_activation, 0.01);
  // The baseline followed the ramp, lagging by about rate·τ = (20/30)·5 ≈ 3.3.
  double mean_baseline = 0.0;
  for (double b : filter.baseline()) mean_baseline += b / kTaxels;
  EXPECT_NEAR(mean_baseline, kRestLevel + 20.0 - 3.3, 1.5);
}

TEST(SkinFilter, DriftWouldActivateWithoutBaselineTracking) {
  // Same ramp with a frozen baseline: proves the previous test can fail.
  SkinFilterParams p;
  p.baseline_time_constant_s = 1e9;
  SkinFilter filter(kTaxels, p);
  std::size_t max_active = 0;
  double max_activation = 0.0;
  run_drift(filter, &max_active, &max_activation);
  EXPECT_GT(max_active, kTaxels / 2);
  EXPECT_GT(max_activation, 0.05);
}

TEST(SkinFilter, PressDetectedAfterPersistenceAndGoneAfterRelease) {
  for (bool with_neighbours : {false, true}) {
    SCOPED_TRACE(with_neighbours ? "with neighbour rule" : "without neighbour rule");
    SkinFilterParams p;
    p.min_persistence = 3;
    SkinFilter filter(kTaxels, p, with_neighbours ? grid_neighbours() : std::vector<std::vector<int>>{});
    FrameMaker maker(11);
    calibrate(filter, maker);
    std::vector<std::uint8_t> f;
    for (int k = 0; k < 100; ++k) {  // 2 s of rest
      maker.fill(f, 0.0);
      ASSERT_EQ(filter.update(f.data(), f.size(), kSkinDt), SkinVerdict::kOk);
      ASSERT_EQ(filter.summary().active, 0u);
    }
    const std::vector<double> baseline_before = filter.baseline();

    // A 2 x 5 block (rows 4-5, columns 10-14 of the 24-wide grid), +120 for 0.5 s.
    std::vector<std::size_t> block;
    for (int r = 4; r <= 5; ++r)
      for (int c = 10; c <= 14; ++c) block.push_back(static_cast<std::size_t>(r * 24 + c));
    const int press_frames = static_cast<int>(0.5 / kSkinDt);
    for (int k = 1; k <= press_frames; ++k) {
      maker.fill(f, 0.0);
      for (std::size_t i : block) f[i] = static_cast<std::uint8_t>(f[i] + 120);
      ASSERT_EQ(filter.update(f.data(), f.size(), kSkinDt), SkinVerdict::kOk);
      EXPECT_EQ(filter.summary().candidates, block.size()) << "frame " << k;
      if (k < p.min_persistence) {
        EXPECT_EQ(filter.summary().active, 0u) << "frame " << k;
        for (std::size_t i : block) EXPECT_EQ(filter.activations()[i], 0.0);
      } else {
        EXPECT_EQ(filter.summary().active, block.size()) << "frame " << k;
        for (std::size_t i : block) EXPECT_GT(filter.activations()[i], 0.5) << "taxel " << i;
        EXPECT_NEAR(filter.summary().sum, block.size() * (120.0 - 5.0) / 145.0, 0.2);
        EXPECT_NE(std::find(block.begin(), block.end(),
                            static_cast<std::size_t>(filter.summary().max_taxel)),
                  block.end());
      }
    }
    // Baseline frozen under the press.
    for (std::size_t i : block) EXPECT_NEAR(filter.baseline()[i], baseline_before[i], 1e-12);

    // Release: gone on the first frame, and stays gone.
    for (int k = 0; k < 50; ++k) {
      maker.fill(f, 0.0);
      ASSERT_EQ(filter.update(f.data(), f.size(), kSkinDt), SkinVerdict::kOk);
      EXPECT_EQ(filter.summary().active, 0u) << "release frame " << k;
      EXPECT_EQ(filter.summary().sum, 0.0);
      EXPECT_EQ(filter.summary().max_taxel, -1);
    }
  }
}

// Each frame, 5 random taxels fire at 255 for exactly one frame.
std::size_t run_spikes(SkinFilter& filter) {
  FrameMaker maker(3);
  calibrate(filter, maker);
  std::uniform_int_distribution<std::size_t> pick(0, kTaxels - 1);
  std::vector<std::uint8_t> f;
  std::vector<bool> hit_last(kTaxels, false), hit_now(kTaxels, false);
  std::size_t max_active = 0;
  for (int k = 0; k < 1000; ++k) {
    maker.fill(f, 0.0);
    std::fill(hit_now.begin(), hit_now.end(), false);
    for (int s = 0; s < 5;) {
      const std::size_t i = pick(maker.rng());
      if (hit_last[i] || hit_now[i]) continue;  // single-frame spikes only
      hit_now[i] = true;
      f[i] = 255;
      ++s;
    }
    std::swap(hit_last, hit_now);
    EXPECT_EQ(filter.update(f.data(), f.size(), kSkinDt), SkinVerdict::kOk);
    EXPECT_EQ(filter.summary().candidates, 5u);
    max_active = std::max(max_active, filter.summary().active);
  }
  return max_active;
}

TEST(SkinFilter, SingleFrameSpikesRejected) {
  SkinFilter filter(kTaxels, SkinFilterParams{});
  EXPECT_EQ(run_spikes(filter), 0u);
  // Spikes never froze a baseline for long: all still near the rest level.
  for (double b : filter.baseline()) EXPECT_NEAR(b, kRestLevel, 2.5);
}

TEST(SkinFilter, SpikesWouldPassWithoutPersistence) {
  SkinFilterParams p;
  p.min_persistence = 1;
  SkinFilter filter(kTaxels, p);
  EXPECT_EQ(run_spikes(filter), 5u);
}

TEST(SkinFilter, IsolatedStuckTaxelSuppressedWithNeighbourList) {
  SkinFilter with(kTaxels, {}, grid_neighbours());
  SkinFilter without(kTaxels, {});
  FrameMaker m1(5), m2(5);
  calibrate(with, m1);
  calibrate(without, m2);
  std::vector<std::uint8_t> f;
  for (int k = 0; k < 50; ++k) {  // taxel 200 stuck high for 1 s
    m1.fill(f, 0.0);
    f[200] = 250;
    ASSERT_EQ(with.update(f.data(), f.size(), kSkinDt), SkinVerdict::kOk);
    ASSERT_EQ(without.update(f.data(), f.size(), kSkinDt), SkinVerdict::kOk);
  }
  EXPECT_TRUE(with.uses_neighbours());
  EXPECT_EQ(with.summary().active, 0u);
  EXPECT_EQ(with.summary().suppressed, 1u);
  EXPECT_EQ(with.activations()[200], 0.0);
  EXPECT_EQ(without.summary().active, 1u);
  EXPECT_EQ(without.activations()[200], 1.0);
}

TEST(SkinFilter, BadFramesRejectedAndStateUnchanged) {
  SkinFilterParams p;
  p.calibration_frames = 10;
  SkinFilter filter(kTaxels, p);
  std::vector<std::uint8_t> f(kTaxels + 1, kRestLevel);
  // Rejected frames do not count towards the calibration.
  EXPECT_EQ(filter.update(f.data(), kTaxels - 1, kSkinDt), SkinVerdict::kWrongLength);
  FrameMaker maker(9);
  calibrate(filter, maker);

  std::vector<std::uint8_t> press;
  maker.fill(press, 0.0);
  for (std::size_t i = 0; i < 10; ++i) press[i] = 200;
  for (int k = 0; k < 5; ++k) ASSERT_EQ(filter.update(press.data(), press.size(), kSkinDt), SkinVerdict::kOk);
  const std::vector<double> act = filter.activations();
  const std::vector<double> base = filter.baseline();
  const std::size_t active = filter.summary().active;
  ASSERT_EQ(active, 10u);

  std::vector<std::uint8_t> rest(kTaxels + 1, 0);
  EXPECT_EQ(filter.update(rest.data(), kTaxels - 1, kSkinDt), SkinVerdict::kWrongLength);
  EXPECT_EQ(filter.update(rest.data(), kTaxels + 1, kSkinDt), SkinVerdict::kWrongLength);
  EXPECT_EQ(filter.update(rest.data(), 0, kSkinDt), SkinVerdict::kWrongLength);
  EXPECT_EQ(filter.update(nullptr, kTaxels, kSkinDt), SkinVerdict::kNullFrame);
  EXPECT_EQ(filter.update(rest.data(), kTaxels, 0.0), SkinVerdict::kBadDt);
  EXPECT_EQ(filter.update(rest.data(), kTaxels, -0.02), SkinVerdict::kBadDt);
  EXPECT_EQ(filter.update(rest.data(), kTaxels, std::numeric_limits<double>::quiet_NaN()),
            SkinVerdict::kBadDt);
  EXPECT_TRUE(skinwbc::sensors::is_rejection(SkinVerdict::kWrongLength));
  EXPECT_FALSE(skinwbc::sensors::is_rejection(SkinVerdict::kCalibrating));

  EXPECT_EQ(filter.activations(), act);
  EXPECT_EQ(filter.baseline(), base);
  EXPECT_EQ(filter.summary().active, active);
  // Persistence counters untouched too: the press continues without a re-arm delay.
  ASSERT_EQ(filter.update(press.data(), press.size(), kSkinDt), SkinVerdict::kOk);
  EXPECT_EQ(filter.summary().active, 10u);
}

TEST(SkinFilter, RecalibrateRestartsCalibration) {
  SkinFilter filter(kTaxels, {});
  FrameMaker maker(1);
  calibrate(filter, maker);
  filter.recalibrate();
  EXPECT_FALSE(filter.calibrated());
  std::vector<std::uint8_t> f(kTaxels, 90);
  for (int k = 0; k < filter.params().calibration_frames; ++k)
    EXPECT_EQ(filter.update(f.data(), f.size(), kSkinDt), SkinVerdict::kCalibrating);
  EXPECT_EQ(filter.baseline()[17], 90.0);
}

TEST(SkinFilter, NoAllocationPerFrame) {
  SkinFilter filter(kTaxels, {}, grid_neighbours());
  // Frames prepared outside the guard.
  FrameMaker maker(2);
  std::vector<std::vector<std::uint8_t>> frames(200);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    maker.fill(frames[k], 0.0);
    if (k >= 120 && k < 160)
      for (std::size_t i = 30; i < 40; ++i) frames[k][i] = 200;
    if (k % 7 == 0) frames[k][300] = 255;
  }
  skinwbc::test::AllocationGuard guard;
  int ok = 0;
  for (const auto& f : frames) ok += filter.update(f.data(), f.size(), kSkinDt) == SkinVerdict::kOk;
  ok += filter.update(frames[0].data(), 3, kSkinDt) == SkinVerdict::kOk;
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(ok, 200 - filter.params().calibration_frames);
}

// ----------------------------------------------------------------- F/T ----

constexpr double kPi = 3.14159265358979323846;

Wrench constant_bias() { return {3.7, -1.1, 0.3 * 9.81, 0.05, -0.2, 0.013}; }

void tare(FtFilter& filter, const Wrench& w) {
  for (int k = 0; k < filter.params().tare_samples; ++k) ASSERT_EQ(filter.update(w), FtVerdict::kTaring);
  ASSERT_TRUE(filter.tared());
}

/// Steady-state gain in dB of axis 0 for a unit sine at `freq_hz`, by
/// projecting the output onto sin and cos over whole periods.
double measured_gain_db(const FtFilterParams& p, double freq_hz) {
  FtFilter filter(p);
  tare(filter, Wrench{});
  const int settle = static_cast<int>(2.0 * p.sample_rate_hz);
  const int periods = 20;
  const int n = static_cast<int>(std::round(periods * p.sample_rate_hz / freq_hz));
  double s = 0.0, c = 0.0;
  for (int k = 0; k < settle + n; ++k) {
    const double phase = 2.0 * kPi * freq_hz * k / p.sample_rate_hz;
    Wrench w{};
    w[0] = std::sin(phase);
    EXPECT_EQ(filter.update(w), FtVerdict::kOk);
    if (k >= settle) {
      s += filter.wrench()[0] * std::sin(phase);
      c += filter.wrench()[0] * std::cos(phase);
    }
  }
  const double amplitude = 2.0 / n * std::hypot(s, c);
  return 20.0 * std::log10(amplitude);
}

TEST(FtFilter, ParamsValidationNamesTheField) {
  auto make = [](const FtFilterParams& p) { FtFilter f(p); };
  FtFilterParams p;
  p.sample_rate_hz = 0.0;
  expect_throw_naming(p, make, "sample_rate_hz");
  p = {};
  p.cutoff_hz = 500.0;  // = Nyquist at 1 kHz
  expect_throw_naming(p, make, "cutoff_hz");
  p = {};
  p.cutoff_hz = -1.0;
  expect_throw_naming(p, make, "cutoff_hz");
  p = {};
  p.tare_samples = 0;
  expect_throw_naming(p, make, "tare_samples");
  p = {};
  p.f_max = std::numeric_limits<double>::infinity();
  expect_throw_naming(p, make, "f_max");
  p = {};
  p.t_max = 0.0;
  expect_throw_naming(p, make, "t_max");
}

TEST(FtFilter, TareRemovesConstantBiasExactly) {
  FtFilter filter(FtFilterParams{});
  const Wrench bias = constant_bias();
  tare(filter, bias);
  for (int a = 0; a < 6; ++a) EXPECT_EQ(filter.bias()[a], bias[a]);
  for (int k = 0; k < 1000; ++k) {
    ASSERT_EQ(filter.update(bias), FtVerdict::kOk);
    for (int a = 0; a < 6; ++a) ASSERT_EQ(filter.wrench()[a], 0.0) << "axis " << a;
  }
  // A contact of +5 N on z and 0.4 N·m about x shows up on top of the bias.
  Wrench pressed = bias;
  pressed[2] += 5.0;
  pressed[3] += 0.4;
  for (int k = 0; k < 2000; ++k) ASSERT_EQ(filter.update(pressed), FtVerdict::kOk);
  EXPECT_NEAR(filter.wrench()[2], 5.0, 1e-9);
  EXPECT_NEAR(filter.wrench()[3], 0.4, 1e-9);
  EXPECT_NEAR(filter.wrench()[0], 0.0, 1e-12);

  // retare() with the new load as the reference zeroes it again.
  filter.retare();
  EXPECT_FALSE(filter.tared());
  EXPECT_EQ(filter.wrench()[2], 0.0);
  tare(filter, pressed);
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(filter.update(pressed), FtVerdict::kOk);
    for (int a = 0; a < 6; ++a) ASSERT_EQ(filter.wrench()[a], 0.0);
  }
}

TEST(FtFilter, TareAveragesNoisySamples) {
  FtFilterParams p;
  p.tare_samples = 4;
  FtFilter filter(p);
  for (double x : {1.0, 2.0, 3.0, 6.0}) {
    Wrench w{};
    w[1] = x;
    ASSERT_EQ(filter.update(w), FtVerdict::kTaring);
  }
  EXPECT_DOUBLE_EQ(filter.bias()[1], 3.0);
}

TEST(FtFilter, BiquadDcGainIsOne) {
  const auto c = skinwbc::sensors::butterworth_lowpass(30.0, 1000.0);
  EXPECT_NEAR((c.b0 + c.b1 + c.b2) / (1.0 + c.a1 + c.a2), 1.0, 1e-12);
  FtFilter filter(FtFilterParams{});
  tare(filter, Wrench{});
  const Wrench step{10.0, -20.0, 30.0, 1.0, -2.0, 3.0};
  for (int k = 0; k < 3000; ++k) ASSERT_EQ(filter.update(step), FtVerdict::kOk);
  for (int a = 0; a < 6; ++a) EXPECT_NEAR(filter.wrench()[a], step[a], 1e-9 * std::abs(step[a]));
}

TEST(FtFilter, GainAtCutoffIsMinus3dB) {
  for (double fc : {5.0, 30.0, 100.0, 200.0}) {
    SCOPED_TRACE("cutoff " + std::to_string(fc) + " Hz");
    FtFilterParams p;
    p.sample_rate_hz = 1000.0;
    p.cutoff_hz = fc;
    EXPECT_NEAR(measured_gain_db(p, fc), -3.0103, 0.1);
    EXPECT_NEAR(measured_gain_db(p, fc / 10.0), 0.0, 0.05);  // pass band flat
    if (fc <= 30.0) {
      EXPECT_LT(measured_gain_db(p, fc * 10.0), -35.0);  // ≈ −40 dB/decade
    }
  }
}

TEST(FtFilter, BadSamplesRejectedAndStateUnchanged) {
  FtFilterParams p;
  p.f_max = 100.0;
  p.t_max = 10.0;
  FtFilter filter(p);
  // A NaN during the tare does not count towards it.
  Wrench nan_w = constant_bias();
  nan_w[4] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(filter.update(nan_w), FtVerdict::kNonFinite);
  tare(filter, constant_bias());
  EXPECT_EQ(filter.bias(), constant_bias());

  auto sample = [](int k) {
    Wrench w = constant_bias();
    w[0] += 5.0 * std::sin(0.05 * k);
    w[5] += 0.5 * std::cos(0.03 * k);
    return w;
  };
  for (int k = 0; k < 300; ++k) ASSERT_EQ(filter.update(sample(k)), FtVerdict::kOk);
  const FtFilter reference = filter;  // copy of the full state

  Wrench inf_w = sample(0);
  inf_w[2] = -std::numeric_limits<double>::infinity();
  Wrench big_f{60.0, 60.0, 60.0, 0, 0, 0};  // ‖F‖ = 104 N > 100
  Wrench big_t{0, 0, 0, 6.0, 6.0, 6.0};     // ‖T‖ = 10.4 N·m > 10
  EXPECT_EQ(filter.update(nan_w), FtVerdict::kNonFinite);
  EXPECT_EQ(filter.update(inf_w), FtVerdict::kNonFinite);
  EXPECT_EQ(filter.update(big_f), FtVerdict::kForceOutOfRange);
  EXPECT_EQ(filter.update(big_t), FtVerdict::kTorqueOutOfRange);
  EXPECT_TRUE(skinwbc::sensors::is_rejection(FtVerdict::kNonFinite));
  EXPECT_FALSE(skinwbc::sensors::is_rejection(FtVerdict::kTaring));
  EXPECT_EQ(filter.wrench(), reference.wrench());

  // Same subsequent samples → bit-identical outputs: the state was untouched.
  FtFilter ref = reference;
  for (int k = 300; k < 400; ++k) {
    ASSERT_EQ(filter.update(sample(k)), FtVerdict::kOk);
    ASSERT_EQ(ref.update(sample(k)), FtVerdict::kOk);
    ASSERT_EQ(filter.wrench(), ref.wrench()) << "sample " << k;
  }
}

TEST(FtFilter, NoAllocationPerSample) {
  FtFilter filter(FtFilterParams{});
  Wrench nan_w{};
  nan_w[0] = std::numeric_limits<double>::quiet_NaN();
  skinwbc::test::AllocationGuard guard;
  double acc = 0.0;
  for (int k = 0; k < 2000; ++k) {
    Wrench w = constant_bias();
    w[1] += std::sin(0.01 * k);
    filter.update(w);
    if (k % 100 == 0) filter.update(nan_w);
    acc += filter.wrench()[1];
  }
  filter.retare();
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_TRUE(std::isfinite(acc));
}

}  // namespace
