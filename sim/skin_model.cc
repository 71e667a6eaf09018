#include "sim/skin_model.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace skinwbc::sim {
namespace {
constexpr double kPi = 3.14159265358979323846;

[[noreturn]] void bad(const char* what, const char* expected, double got) {
  std::ostringstream os;
  os << "SkinConfig: " << what << " must be " << expected << ", got " << got;
  throw std::invalid_argument(os.str());
}

double wrap(double a) {  // to (−π, π]
  a = std::fmod(a + kPi, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi;
}
}  // namespace

SkinModel::SkinModel(const SkinConfig& c) : config_(c), rng_(c.seed) {
  auto positive = [](const char* name, double v) {
    if (!(v > 0) || !std::isfinite(v)) bad(name, "finite and > 0", v);
  };
  auto non_negative = [](const char* name, double v) {
    if (!(v >= 0) || !std::isfinite(v)) bad(name, "finite and >= 0", v);
  };
  positive("radius", c.radius);
  positive("sigma", c.sigma);
  positive("time_constant", c.time_constant);
  positive("drift_time_constant", c.drift_time_constant);
  non_negative("gain", c.gain);
  non_negative("baseline_min", c.baseline_min);
  non_negative("drift_std", c.drift_std);
  non_negative("noise_std", c.noise_std);
  non_negative("spurious_rate", c.spurious_rate);
  if (!std::isfinite(c.z_min) || !(c.z_max > c.z_min) || !std::isfinite(c.z_max)) {
    bad("z_max", "finite and > z_min", c.z_max);
  }
  if (!(c.baseline_max >= c.baseline_min) || !(c.baseline_max <= 255)) {
    bad("baseline_max", "in [baseline_min, 255]", c.baseline_max);
  }
  if (!(c.spurious_min >= 0 && c.spurious_min <= 255)) bad("spurious_min", "in [0, 255]", c.spurious_min);

  const double dz = (c.z_max - c.z_min) / (kRings - 1);
  for (int r = 0; r < kRings; ++r) {
    for (int k = 0; k < kPerRing; ++k) {
      const int j = r * kPerRing + k;
      const double th = wrap(2 * kPi * (k + 0.5 * (r % 2)) / kPerRing);
      theta_[j] = th;
      pos_[j] = {c.radius * std::cos(th), c.radius * std::sin(th), c.z_min + r * dz};
      nrm_[j] = {std::cos(th), std::sin(th), 0.0};
      baseline_[j] = c.baseline_min + (c.baseline_max - c.baseline_min) * uniform_(rng_);
    }
  }
}

double SkinModel::surface_distance2(int j, double z, double theta) const {
  const double dz = pos_[j][2] - z;
  const double arc = config_.radius * wrap(theta_[j] - theta);
  return dz * dz + arc * arc;
}

int SkinModel::nearest_taxel(const Vec3& x) const {
  const double th = std::atan2(x[1], x[0]);
  int best = 0;
  double best_d2 = surface_distance2(0, x[2], th);
  for (int j = 1; j < kNumTaxels; ++j) {
    const double d2 = surface_distance2(j, x[2], th);
    if (d2 < best_d2) {
      best_d2 = d2;
      best = j;
    }
  }
  return best;
}

void SkinModel::update(double dt, const ContactInfo* contacts, int n,
                       std::uint8_t (&raw)[kNumTaxels]) {
  if (!(dt > 0) || !std::isfinite(dt)) {
    std::ostringstream os;
    os << "SkinModel: update dt must be finite and > 0 s, got " << dt;
    throw std::invalid_argument(os.str());
  }
  if (n < 0 || (n > 0 && contacts == nullptr)) {
    throw std::invalid_argument("SkinModel: update needs n >= 0 contacts and a non-null array, got n = " +
                                std::to_string(n));
  }
  const SkinConfig& c = config_;
  target_.fill(0.0);
  const double inv_2s2 = 1.0 / (2 * c.sigma * c.sigma);
  for (int i = 0; i < n; ++i) {
    const ContactInfo& ci = contacts[i];
    if (!ci.in_contact || !(ci.normal_force > 0)) continue;
    const Vec3& x = ci.point_in_forearm_frame;
    const double th = std::atan2(x[1], x[0]);
    const double amp = c.gain * ci.normal_force;
    for (int j = 0; j < kNumTaxels; ++j) {
      const double d2 = surface_distance2(j, x[2], th);
      if (d2 < 25 * c.sigma * c.sigma) target_[j] += amp * std::exp(-d2 * inv_2s2);
    }
  }
  const double lag = 1.0 - std::exp(-dt / c.time_constant);
  const double drift_decay = std::exp(-dt / c.drift_time_constant);
  const double drift_kick = c.drift_std * std::sqrt(1.0 - drift_decay * drift_decay);
  const double p_fire = c.spurious_rate * dt;
  for (int j = 0; j < kNumTaxels; ++j) {
    p_[j] += lag * (target_[j] - p_[j]);
    drift_[j] = drift_[j] * drift_decay + drift_kick * normal_(rng_);
    const double v = baseline_[j] + drift_[j] + p_[j] + c.noise_std * normal_(rng_);
    double out = std::clamp(std::round(v), 0.0, 255.0);
    // One uniform per taxel per update whether or not a burst runs, so the
    // random stream does not depend on the bursts.
    const double u = uniform_(rng_);
    if (burst_left_[j] == 0 && u < p_fire) {
      // u < p_fire is uniform on [0, p_fire): reuse it for duration and value.
      const double w = u / p_fire;
      burst_left_[j] = static_cast<std::uint8_t>(1 + std::min(2, static_cast<int>(w * 3)));
      const double frac = std::fmod(w * 3, 1.0);
      burst_value_[j] = static_cast<std::uint8_t>(
          std::round(c.spurious_min + (255.0 - c.spurious_min) * frac));
    }
    if (burst_left_[j] > 0) {
      out = std::max(out, static_cast<double>(burst_value_[j]));
      --burst_left_[j];
    }
    raw[j] = static_cast<std::uint8_t>(out);
  }
}

}  // namespace skinwbc::sim
