#pragma once
/// @file
/// Cleans the raw frames of one tactile-skin patch (e.g. the 384 taxels of the
/// iCub forearm, Calandra sec. IV-A) into activations in [0, 1], the skin input
/// s of the gating network (Calandra eq. (6)). This is the algorithm of the
/// skin-reader process; it knows nothing about DDS.
///
/// Input per cycle:  raw frame r (N bytes, 0..255, larger = more pressure) and
///                   the time step dt [s] since the previous frame.
/// Outputs per cycle: activation a_i ∈ [0, 1] per taxel (0 = at baseline) and a
///                   SkinSummary (Σ a_i, number of active taxels, max a_i).
///
/// Why: the iCub skin has "high levels of noise. Even without contacts, some
/// sensors will occasionally fire as if in presence of strong forces applied"
/// and its offsets drift (Calandra sec. IV-C). Per taxel i, in this order:
///
///  0. Calibration: the first `calibration_frames` frames give the initial
///     baseline b_i = median(r_i) (the median, so a spike during calibration
///     does not shift it). Activations are 0 and update() returns
///     kCalibrating until calibration is complete.
///  1. Baseline and drift removal. With d_i = r_i − b_i:
///       contact candidate   c_i = (d_i > contact_threshold)
///       if not c_i:  b_i ← b_i + α (r_i − b_i),   α = 1 − exp(−dt / τ)
///     i.e. an exponential moving average with time constant
///     τ = `baseline_time_constant_s` that is frozen while the taxel is
///     pressed. (Deviations *below* the baseline are never contact in this
///     sensor convention, so they are always tracked: a taxel whose offset
///     drops cannot freeze its baseline.)
///  2. Spike rejection.
///       p_i ← c_i ? min(p_i + 1, P) : 0,      P = `min_persistence`
///       active_i = (p_i ≥ P)
///     A candidate counts only after P consecutive frames above threshold; a
///     one-frame "fire" never gets through when P ≥ 2 (P = 1 disables the rule).
///     Optional isolated-taxel rule: given a neighbour list (which taxels touch
///     which, from the patch layout), an active taxel none of whose neighbours
///     is active is suppressed (a real press spans several taxels). Without a
///     neighbour list the rule is skipped.
///  3. Output scaling, for active taxels only (others output 0):
///       a_i = clamp((d_i − deadband) / (full_scale − deadband), 0, 1)
///     where d_i uses the frozen baseline.
///
/// Bad input is a verdict, never an exception and never data: a frame of the
/// wrong length, a null frame or a non-finite / non-positive dt returns a
/// rejection verdict (the caller counts it and does not publish); state and
/// outputs are left exactly as after the last accepted frame.
///
/// Real time: all buffers are allocated in the constructor; update() never
/// allocates.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace skinwbc::sensors {

/// Parameters of SkinFilter; counts are raw skin units (0..255 scale).
struct SkinFilterParams {
  /// Frames whose per-taxel median gives the initial baseline. ≥ 1.
  int calibration_frames = 50;
  /// τ of the baseline EMA [s]. > 0. Slow enough not to swallow a contact
  /// that starts gently; fast enough to follow thermal drift.
  double baseline_time_constant_s = 5.0;
  /// d_i above this is a contact candidate and freezes b_i [counts]. > 0.
  double contact_threshold = 10.0;
  /// Consecutive candidate frames before a taxel is active. ≥ 1.
  int min_persistence = 3;
  /// Counts above baseline mapped to activation 0. ≥ 0.
  double deadband = 5.0;
  /// Counts above baseline mapped to activation 1. > deadband.
  double full_scale = 150.0;

  /// Throws std::invalid_argument naming the field, expected vs got.
  void validate() const;
};

/// Outcome of one SkinFilter::update() call.
enum class SkinVerdict {
  kOk,           ///< frame accepted, outputs updated
  kCalibrating,  ///< frame accepted into the calibration; outputs are 0
  kWrongLength,  ///< rejected: n != size()
  kNullFrame,    ///< rejected: taxels == nullptr
  kBadDt,        ///< rejected: dt not finite or ≤ 0
};

/// True for the verdicts that reject the frame (the caller counts them and
/// publishes nothing); kCalibrating is accepted but carries no activations.
inline bool is_rejection(SkinVerdict v) {
  return v == SkinVerdict::kWrongLength || v == SkinVerdict::kNullFrame ||
         v == SkinVerdict::kBadDt;
}
const char* to_string(SkinVerdict v);

/// Patch summary of the last accepted frame.
struct SkinSummary {
  double sum = 0.0;              ///< Σ a_i
  double max = 0.0;              ///< max a_i (0 when nothing is active)
  int max_taxel = -1;            ///< index of the max, −1 when nothing is active
  std::size_t active = 0;        ///< taxels with a_i > 0 after all rules
  std::size_t candidates = 0;    ///< taxels above threshold this frame (incl. active)
  std::size_t suppressed = 0;    ///< active taxels dropped by the isolated-taxel rule
};

class SkinFilter {
 public:
  /// @param num_taxels  N, the frame length (e.g. 384). ≥ 1.
  /// @param params      validated here.
  /// @param neighbours  empty, or N lists: neighbours[i] = taxels adjacent to
  ///                    i (indices in [0, N), not i). Enables the isolated-
  ///                    taxel rule. Throws std::invalid_argument otherwise.
  SkinFilter(std::size_t num_taxels, const SkinFilterParams& params,
             const std::vector<std::vector<int>>& neighbours = {});

  /// Processes one raw frame; never throws, never allocates.
  SkinVerdict update(const std::uint8_t* taxels, std::size_t n, double dt);

  /// Restarts the calibration (e.g. after the skin was re-powered).
  void recalibrate();

  std::size_t size() const { return num_taxels_; }
  bool calibrated() const { return calibrated_; }
  bool uses_neighbours() const { return !neighbour_offsets_.empty(); }
  const SkinFilterParams& params() const { return params_; }

  /// a_i of the last accepted frame, size() values.
  const std::vector<double>& activations() const { return activation_; }
  /// b_i (meaningful once calibrated()), size() values.
  const std::vector<double>& baseline() const { return baseline_; }
  const SkinSummary& summary() const { return summary_; }

 private:
  void finish_calibration();
  void clear_outputs();

  std::size_t num_taxels_;
  SkinFilterParams params_;

  // Neighbour list flattened (CSR): neighbours of i are
  // neighbour_index_[neighbour_offsets_[i] .. neighbour_offsets_[i + 1]).
  std::vector<std::size_t> neighbour_offsets_;
  std::vector<std::size_t> neighbour_index_;

  // Calibration: frame-major copy of the first calibration_frames frames.
  std::vector<std::uint8_t> calibration_buffer_;
  int calibration_count_ = 0;
  bool calibrated_ = false;

  std::vector<double> baseline_;
  std::vector<int> persistence_;
  std::vector<std::uint8_t> active_;  // after persistence, before isolated rule
  std::vector<double> activation_;
  SkinSummary summary_;
};

}  // namespace skinwbc::sensors
