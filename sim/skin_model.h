#pragma once
/// @file
/// Forearm tactile skin: 384 taxels (Calandra et al., Sec. IV: "The skin
/// input s from the forearm consists of 384 sensors", each reading in
/// [0, 255] "correlated to the force applied orthogonally to the sensor").
///
/// @verbatim
///                    ┌──────────────────────────────┐
///   ContactInfo[] ──▶│           SkinModel          │──▶ raw[384]  (uint8, counts)
///   dt (s)        ──▶│ kernel → lag → +baseline,    │
///                    │ drift, noise, spurious fires │
///                    └──────────────────────────────┘
/// @endverbatim
///
/// Layout (forearm = DH frame 3, z along the forearm): a cylinder of radius
/// r around the z axis, kRings = 16 rings equally spaced over z ∈
/// [z_min, z_max] × kPerRing = 24 taxels per ring, odd rings rotated by half
/// a pitch. Taxel j = ring * 24 + k sits at (r cos θ, r sin θ, z_ring) with
/// outward normal (cos θ, sin θ, 0), θ = 2π (k + ½ (ring mod 2)) / 24.
///
/// Per update(dt), for each taxel j:
///   target_j = gain Σ_contacts f_n exp(−s_j² / (2σ²)),
///     s_j² = (z_j − z_c)² + (r Δθ_j)²  (surface distance to the contact
///     point c projected on the skin cylinder, Δθ wrapped to (−π, π]);
///   p_j ← p_j + (1 − e^{−dt/τ}) (target_j − p_j)        mechanical lag;
///   d_j ← d_j e^{−dt/τ_d} + σ_d √(1 − e^{−2dt/τ_d}) ξ   slow drift (OU);
///   raw_j = clamp(round(b_j + d_j + p_j + σ_n ξ'), 0, 255), b_j the
///     per-taxel baseline drawn once in [baseline_min, baseline_max];
///   a spurious fire starts with probability spurious_rate·dt when none is
///   running, lasts 1–3 updates and holds raw_j ≥ U[spurious_min, 255].
/// All randomness from one seeded std::mt19937_64: same seed and inputs give
/// the same frames. update() allocates nothing.

#include <array>
#include <cstdint>
#include <random>

#include "sim/obstacle.h"

namespace skinwbc::sim {

struct SkinConfig {
  double radius = 0.03;        ///< m, skin cylinder = the forearm capsule radius
  double z_min = 0.02;         ///< m, first ring (forearm cover, elbow side)
  double z_max = 0.14;         ///< m, last ring (wrist at z = 0.137)
  double sigma = 0.01;         ///< m, spatial kernel width
  double gain = 40.0;          ///< counts per N of normal force at the kernel centre
  double time_constant = 0.08; ///< s, τ of the mechanical lag, > 0
  double baseline_min = 5.0;   ///< counts
  double baseline_max = 20.0;  ///< counts
  double drift_std = 2.0;      ///< counts, stationary std of the drift
  double drift_time_constant = 20.0;  ///< s, > 0
  double noise_std = 1.5;      ///< counts, white noise per update
  double spurious_rate = 0.02; ///< spurious fires per taxel per second
  double spurious_min = 150.0; ///< counts, lowest spurious value
  std::uint64_t seed = 1;
};

class SkinModel {
 public:
  static constexpr int kRings = 16;
  static constexpr int kPerRing = 24;
  static constexpr int kNumTaxels = kRings * kPerRing;  // 384

  /// Throws std::invalid_argument naming the bad field.
  explicit SkinModel(const SkinConfig& config = {});

  const SkinConfig& config() const { return config_; }
  /// Taxel position / outward normal in the forearm frame.
  const Vec3& position(int j) const { return pos_[j]; }
  const Vec3& normal(int j) const { return nrm_[j]; }
  /// Per-taxel baseline b_j, counts.
  double baseline(int j) const { return baseline_[j]; }
  /// Lagged pressure p_j (counts, before baseline, drift and noise).
  double pressure(int j) const { return p_[j]; }
  /// Index of the taxel nearest (in surface distance) a forearm-frame point.
  int nearest_taxel(const Vec3& point_in_forearm_frame) const;

  /// Advances dt (> 0) seconds with the given contacts (n >= 0; contacts
  /// with in_contact == false are ignored) and writes the raw frame.
  void update(double dt, const ContactInfo* contacts, int n,
              std::uint8_t (&raw)[kNumTaxels]);

 private:
  double surface_distance2(int j, double z, double theta) const;

  SkinConfig config_;
  std::array<Vec3, kNumTaxels> pos_{};
  std::array<Vec3, kNumTaxels> nrm_{};
  std::array<double, kNumTaxels> theta_{};
  std::array<double, kNumTaxels> baseline_{};
  std::array<double, kNumTaxels> p_{};
  std::array<double, kNumTaxels> drift_{};
  std::array<double, kNumTaxels> target_{};
  std::array<std::uint8_t, kNumTaxels> burst_left_{};
  std::array<std::uint8_t, kNumTaxels> burst_value_{};
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
};

}  // namespace skinwbc::sim
