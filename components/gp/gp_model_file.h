#pragma once
/// @file
/// Text model file for GpModel: versioned, line-oriented, human-readable,
/// full precision (%.17g, so doubles round-trip exactly and a loaded model
/// predicts bit-identically to the saved one).
///
/// Format, version 1 (one record per line, '#' lines are comments):
///   skinwbc-gp 1
///   inputs D
///   outputs P
///   samples n
///   x_mean   m_1 … m_D
///   x_std    s_1 … s_D
///   y_mean   m_1 … m_P
///   y_std    s_1 … s_P
///   output p                         (p = 0 … P−1, each followed by:)
///   log_lengthscales  v_1 … v_D      (standardised units)
///   log_signal_std    v
///   log_noise_std     v
///   jitter            v
///   alpha             a_1 … a_n      (α = K⁻¹ y_standardised, Calandra eq. (10))
///   x                                (then n lines of D values: training inputs, original units)
///   end
///
/// Errors are std::runtime_error naming the file and line (and, for size
/// mismatches, what was expected and what was found).

#include "components/gp/gp_regression.h"

#include <string>

namespace skinwbc::gp {

inline constexpr const char* kModelFileMagic = "skinwbc-gp";
inline constexpr int kModelFileVersion = 1;

/// Writes `model` to `path` (overwrites). Throws std::runtime_error if the
/// file cannot be written.
void save_model(const GpModel& model, const std::string& path);

/// Reads a model written by save_model().
GpModel load_model(const std::string& path);

/// Same, and checks the model's input/output dimension against what the
/// caller expects ("file F: model has 5 inputs, expected 8").
GpModel load_model(const std::string& path, int expected_inputs, int expected_outputs);

}  // namespace skinwbc::gp
