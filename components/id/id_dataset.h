#pragma once
/// @file
/// Training set for a learned contact-free inverse-dynamics model (Calandra
/// sec. IV-B: "learn such ID model from scratch using Gaussian Processes"),
/// built from what the whole-body optimizer recorded, with no DDS in it.
///
/// Input:  the recorded ControlTerms of a contact-free run, one per served
///         cycle (q, q̇ as measured, u the torque command actually sent).
/// Output: X (n×12) = [q(4), q̇(4), q̈(4)] and Y (n×4) = u, rows in cycle
///         order — the inputs and outputs skinwbc_id_model's `model = gp`
///         queries, ready for gp::GpModel::train().
///
///   τ = M(q) q̈ + h(q, q̇) + ε(q, q̇, q̈)        Calandra eqs. (1)-(2)
///
/// The target is the desired (commanded) torque u, as in Calandra IV-A
/// ("we use the desired torques … as targets y"), so whatever lies between
/// command and motion — viscous friction F_v q̇ (eq. 2), wrong CAD masses,
/// the motor board — is learned along with M, C and g.
///
/// Which u goes with which q̈. The state q_k, q̇_k of cycle k is sampled at
/// t_k; the optimizer's u_k is computed from it and held over the step
/// t_k → t_{k+1} (the sim applies it for one dt), so u_k produces the
/// acceleration of that step, whose average is (q̇_{k+1} − q̇_k)/dt — the
/// acceleration at the step's midpoint t_k + dt/2, not at t_k (where the
/// acceleration jumps from u_{k−1}'s to u_k's). Row k is therefore
///   X_k = [q_k, q̇_k, q̈(t_k + dt/2)],   Y_k = u_k,
/// which is also what the running node does: it queries the model at the
/// state of cycle k and its output joins u_k. (q and q̇ change by O(dt)
/// over that half step; they are taken at t_k because that is where the node
/// queries them.)
///
/// q̈ is not measured. It is the slope of a local quadratic least-squares
/// fit to the recorded q̇ (a Savitzky–Golay differentiator) over the 2w
/// cycles k−w+1 … k+w, which are symmetric about t_k + dt/2, evaluated
/// there. Samples whose window is not 2w contiguous cycles (a missing or
/// repeated cycle, sim time not increasing, a NaN/Inf in q, q̇ or u) are
/// skipped. Of the rest, cycles with `cycle % stride == 0` are kept; if
/// more than `max_samples` remain, `max_samples` of them evenly spread over
/// the recording (always the first). The result is a deterministic function
/// of the terms and the options.
///
/// Not filtered here (the caller chooses the recording): contacts (use a
/// contact-free run; tau_cm / expert_mask tell), watchdog damping (not in
/// ControlTerms), clamped commands (flags bit 0: still the torque applied,
/// so they are kept).

#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "skinwbc/msg/skinwbc.h"

namespace skinwbc::id {

/// Joints of the arm the ID model serves (= sim::kArmDof).
inline constexpr int kIdJoints = 4;
/// Model inputs [q, q̇, q̈] and outputs τ.
inline constexpr int kIdInputs = 3 * kIdJoints;
inline constexpr int kIdOutputs = kIdJoints;

struct IdDatasetOptions {
  /// w: the q̈ fit spans the 2w cycles k−w+1 … k+w; >= 2. The default 40
  /// (80 ms at 1 kHz) is set by the sim's velocity noise
  /// (HardwareConfig::velocity_noise = 5e-3 rad/s white, dt = 1 ms). For a
  /// symmetric window the fitted slope is Σ τ_j q̇_j / (dt Σ τ_j²) with
  /// τ_j the half-integer offsets (the constant and quadratic terms are
  /// orthogonal to it), so its noise is
  ///   σ_q̈ = σ_q̇ / (dt √(Σ τ_j²)),   Σ τ_j² = N (N² − 1)/12,  N = 2w,
  /// = 5e-3 / (1e-3 · 206.5) = 0.024 rad/s² at w = 40 (0.049 at w = 25),
  /// against reference accelerations a (2π f)² of 1.2–4.4 rad/s² peak in
  /// deploy/arm_pd*.xml: 1–2 % of the smallest. The price is a bias from
  /// the cubic part of q̇: relative ω² dt² (Σ τ_j⁴ / Σ τ_j²) / 6 =
  /// 0.16 % at ω = π rad/s (0.5 Hz), far below the noise; wider windows
  /// would start to blur the PD loop's own transients.
  int half_window = 40;
  /// Keep cycles with cycle % stride == 0 (10: one sample per 10 ms); >= 1.
  int stride = 10;
  /// At most this many rows (an exact GP costs O(n³) to train); >= 1.
  int max_samples = 600;
};

struct IdDataset {
  Eigen::MatrixXd X;                  ///< n×12: q (rad), q̇ (rad/s), q̈ (rad/s²)
  Eigen::MatrixXd Y;                  ///< n×4: u (N m)
  std::vector<std::uint64_t> cycles;  ///< n: the cycle k of each row
};

/// Builds the data set described above. Throws std::invalid_argument on
/// bad options, on a sample whose n_joints is not kIdJoints (naming its
/// index and cycle), and when no sample qualifies (saying how long the
/// longest contiguous run was and how long it needs to be).
IdDataset build_id_dataset(const std::vector<msg::ControlTerms>& terms,
                           const IdDatasetOptions& options = {});

}  // namespace skinwbc::id
