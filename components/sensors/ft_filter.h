#pragma once
/// @file
/// Cleans the samples of a 6-axis force/torque sensor (the F/T sensor placed
/// proximally in the iCub upper arm, the input F of the contact experts,
/// Calandra eq. (5)-(6)). This is the algorithm of the F/T-reader process; it
/// knows nothing about DDS.
///
/// Input per sample:  raw wrench w = [fx fy fz tx ty tz] (N, N·m) at the fixed
///                    rate `sample_rate_hz`.
/// Output per sample: filtered, tared wrench y (N, N·m).
///
///   1. Rejection: a raw sample with a NaN/Inf component, ‖(fx,fy,fz)‖ > f_max
///      or ‖(tx,ty,tz)‖ > t_max is a verdict (the caller counts it). It does
///      not update the tare, the filter state or the output. The range check
///      is on the raw sample: it is a plausibility check of the sensor (e.g.
///      saturation or a corrupt packet), independent of the bias.
///   2. Tare: the first `tare_samples` accepted samples give the bias
///        β = (1/M) Σ w_k                      (running mean, exact for a
///                                             constant input)
///      Until then update() returns kTaring and the output is 0. retare()
///      starts a new tare (e.g. with the arm at rest, no contact).
///   3. Low-pass, per axis, on u = w − β: a second-order Butterworth biquad,
///      direct form II transposed,
///        y = b0 u + s1,   s1 ← b1 u − a1 y + s2,   s2 ← b2 u − a2 y,
///      designed by the bilinear transform s = 2 f_s (1 − z⁻¹)/(1 + z⁻¹) with
///      the cutoff pre-warped, K = tan(π f_c / f_s):
///        b0 = b2 = K² / D,  b1 = 2 K² / D,
///        a1 = 2 (K² − 1) / D,  a2 = (1 − √2 K + K²) / D,  D = 1 + √2 K + K².
///      (Oppenheim & Schafer, Discrete-Time Signal Processing, sec. 7.1.2;
///      the pre-warp makes |H(e^{jω_c})| = 1/√2, i.e. −3.01 dB, exactly at
///      f_c.) DC gain is b-sum / (1 + a1 + a2) = 1. The state starts at rest
///      (zero) when a tare completes, which is the steady state for u = 0.
///
/// Real time: fixed-size state, update() never allocates and never throws.

#include <array>
#include <cstddef>

namespace skinwbc::sensors {

/// [fx fy fz tx ty tz], N and N·m.
using Wrench = std::array<double, 6>;

struct FtFilterParams {
  double sample_rate_hz = 1000.0;  ///< f_s > 0
  double cutoff_hz = 30.0;         ///< 0 < f_c < f_s / 2
  int tare_samples = 200;          ///< M ≥ 1
  double f_max = 1000.0;           ///< max plausible ‖force‖ [N], > 0
  double t_max = 100.0;            ///< max plausible ‖torque‖ [N·m], > 0

  /// Throws std::invalid_argument naming the field, expected vs got.
  void validate() const;
};

enum class FtVerdict {
  kOk,                ///< sample accepted, output updated
  kTaring,            ///< sample accepted into the tare; output is 0
  kNonFinite,         ///< rejected: NaN or Inf component
  kForceOutOfRange,   ///< rejected: ‖force‖ > f_max
  kTorqueOutOfRange,  ///< rejected: ‖torque‖ > t_max
};

inline bool is_rejection(FtVerdict v) {
  return v == FtVerdict::kNonFinite || v == FtVerdict::kForceOutOfRange ||
         v == FtVerdict::kTorqueOutOfRange;
}
const char* to_string(FtVerdict v);

/// Coefficients of one biquad, H(z) = (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²).
struct BiquadCoefficients {
  double b0 = 1.0, b1 = 0.0, b2 = 0.0, a1 = 0.0, a2 = 0.0;
};

/// Second-order Butterworth low-pass by the bilinear transform with pre-warp
/// (see the file comment). Throws std::invalid_argument unless
/// 0 < cutoff_hz < sample_rate_hz / 2.
BiquadCoefficients butterworth_lowpass(double cutoff_hz, double sample_rate_hz);

class FtFilter {
 public:
  explicit FtFilter(const FtFilterParams& params);

  /// Processes one raw sample; never throws, never allocates.
  FtVerdict update(const Wrench& raw);

  /// Starts a new tare: the next tare_samples accepted samples give the bias.
  void retare();

  bool tared() const { return tared_; }
  const Wrench& wrench() const { return output_; }  ///< y of the last accepted sample
  const Wrench& bias() const { return bias_; }      ///< β (valid once tared())
  const BiquadCoefficients& coefficients() const { return coeffs_; }
  const FtFilterParams& params() const { return params_; }

 private:
  FtFilterParams params_;
  BiquadCoefficients coeffs_;
  int tare_count_ = 0;
  bool tared_ = false;
  Wrench bias_{};
  Wrench s1_{}, s2_{};  // DF-II-T state per axis
  Wrench output_{};
};

}  // namespace skinwbc::sensors
