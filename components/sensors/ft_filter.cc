#include "components/sensors/ft_filter.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace skinwbc::sensors {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kSqrt2 = 1.41421356237309504880;

[[noreturn]] void throw_field(const char* field, const std::string& expected, double got) {
  std::ostringstream os;
  os << "FtFilterParams." << field << ": expected " << expected << ", got " << got;
  throw std::invalid_argument(os.str());
}

bool finite_positive(double x) { return std::isfinite(x) && x > 0.0; }

}  // namespace

void FtFilterParams::validate() const {
  if (!finite_positive(sample_rate_hz)) throw_field("sample_rate_hz", "finite > 0 Hz", sample_rate_hz);
  if (!(finite_positive(cutoff_hz) && cutoff_hz < 0.5 * sample_rate_hz)) {
    std::ostringstream expected;
    expected << "in (0, " << 0.5 * sample_rate_hz << ") Hz (below Nyquist of sample_rate_hz)";
    throw_field("cutoff_hz", expected.str(), cutoff_hz);
  }
  if (tare_samples < 1) throw_field("tare_samples", ">= 1", tare_samples);
  if (!finite_positive(f_max)) throw_field("f_max", "finite > 0 N", f_max);
  if (!finite_positive(t_max)) throw_field("t_max", "finite > 0 N·m", t_max);
}

const char* to_string(FtVerdict v) {
  switch (v) {
    case FtVerdict::kOk: return "ok";
    case FtVerdict::kTaring: return "taring";
    case FtVerdict::kNonFinite: return "non-finite sample";
    case FtVerdict::kForceOutOfRange: return "force out of range";
    case FtVerdict::kTorqueOutOfRange: return "torque out of range";
  }
  return "unknown";
}

BiquadCoefficients butterworth_lowpass(double cutoff_hz, double sample_rate_hz) {
  FtFilterParams p;
  p.sample_rate_hz = sample_rate_hz;
  p.cutoff_hz = cutoff_hz;
  p.validate();
  // Bilinear transform of H(s) = ω_c² / (s² + √2 ω_c s + ω_c²) with the
  // pre-warped ω_c = 2 f_s tan(π f_c / f_s).
  const double k = std::tan(kPi * cutoff_hz / sample_rate_hz);
  const double k2 = k * k;
  const double d = 1.0 + kSqrt2 * k + k2;
  BiquadCoefficients c;
  c.b0 = k2 / d;
  c.b1 = 2.0 * k2 / d;
  c.b2 = k2 / d;
  c.a1 = 2.0 * (k2 - 1.0) / d;
  c.a2 = (1.0 - kSqrt2 * k + k2) / d;
  return c;
}

FtFilter::FtFilter(const FtFilterParams& params) : params_(params) {
  params_.validate();
  coeffs_ = butterworth_lowpass(params_.cutoff_hz, params_.sample_rate_hz);
}

void FtFilter::retare() {
  tare_count_ = 0;
  tared_ = false;
  bias_.fill(0.0);
  s1_.fill(0.0);
  s2_.fill(0.0);
  output_.fill(0.0);
}

FtVerdict FtFilter::update(const Wrench& raw) {
  for (double x : raw) {
    if (!std::isfinite(x)) return FtVerdict::kNonFinite;
  }
  const double f2 = raw[0] * raw[0] + raw[1] * raw[1] + raw[2] * raw[2];
  const double t2 = raw[3] * raw[3] + raw[4] * raw[4] + raw[5] * raw[5];
  if (f2 > params_.f_max * params_.f_max) return FtVerdict::kForceOutOfRange;
  if (t2 > params_.t_max * params_.t_max) return FtVerdict::kTorqueOutOfRange;

  if (!tared_) {
    // Running mean: β_k = β_{k−1} + (w_k − β_{k−1}) / k is exact for a
    // constant input, so a constant bias is removed to the last bit.
    ++tare_count_;
    for (std::size_t a = 0; a < 6; ++a) bias_[a] += (raw[a] - bias_[a]) / tare_count_;
    if (tare_count_ == params_.tare_samples) {
      tared_ = true;
      s1_.fill(0.0);
      s2_.fill(0.0);
    }
    output_.fill(0.0);
    return FtVerdict::kTaring;
  }

  const BiquadCoefficients& c = coeffs_;
  for (std::size_t a = 0; a < 6; ++a) {
    const double u = raw[a] - bias_[a];
    const double y = c.b0 * u + s1_[a];
    s1_[a] = c.b1 * u - c.a1 * y + s2_[a];
    s2_[a] = c.b2 * u - c.a2 * y;
    output_[a] = y;
  }
  return FtVerdict::kOk;
}

}  // namespace skinwbc::sensors
