#include "components/sensors/skin_filter.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace skinwbc::sensors {
namespace {

[[noreturn]] void throw_field(const char* field, const std::string& expected, double got) {
  std::ostringstream os;
  os << "SkinFilterParams." << field << ": expected " << expected << ", got " << got;
  throw std::invalid_argument(os.str());
}

/// Median of the byte values whose histogram is `hist` (total `count`); the
/// mean of the two middle values for an even count.
double histogram_median(const std::array<int, 256>& hist, int count) {
  const int lo_rank = (count - 1) / 2;  // 0-based ranks of the middle value(s)
  const int hi_rank = count / 2;
  int seen = 0;
  int lo = -1;
  for (int v = 0; v < 256; ++v) {
    seen += hist[v];
    if (lo < 0 && seen > lo_rank) lo = v;
    if (seen > hi_rank) return 0.5 * (lo + v);
  }
  return lo;  // unreachable for count ≥ 1
}

}  // namespace

void SkinFilterParams::validate() const {
  if (calibration_frames < 1) throw_field("calibration_frames", ">= 1", calibration_frames);
  if (!(std::isfinite(baseline_time_constant_s) && baseline_time_constant_s > 0.0))
    throw_field("baseline_time_constant_s", "finite > 0 s", baseline_time_constant_s);
  if (!(std::isfinite(contact_threshold) && contact_threshold > 0.0))
    throw_field("contact_threshold", "finite > 0 counts", contact_threshold);
  if (min_persistence < 1) throw_field("min_persistence", ">= 1 frames", min_persistence);
  if (!(std::isfinite(deadband) && deadband >= 0.0))
    throw_field("deadband", "finite >= 0 counts", deadband);
  if (!(std::isfinite(full_scale) && full_scale > deadband))
    throw_field("full_scale", "finite > deadband (" + std::to_string(deadband) + ")", full_scale);
}

const char* to_string(SkinVerdict v) {
  switch (v) {
    case SkinVerdict::kOk: return "ok";
    case SkinVerdict::kCalibrating: return "calibrating";
    case SkinVerdict::kWrongLength: return "wrong frame length";
    case SkinVerdict::kNullFrame: return "null frame";
    case SkinVerdict::kBadDt: return "bad dt";
  }
  return "unknown";
}

SkinFilter::SkinFilter(std::size_t num_taxels, const SkinFilterParams& params,
                       const std::vector<std::vector<int>>& neighbours)
    : num_taxels_(num_taxels), params_(params) {
  if (num_taxels_ == 0) {
    throw std::invalid_argument("SkinFilter num_taxels: expected >= 1, got 0");
  }
  params_.validate();

  if (!neighbours.empty()) {
    if (neighbours.size() != num_taxels_) {
      std::ostringstream os;
      os << "SkinFilter neighbours: expected " << num_taxels_ << " lists (one per taxel) or none, got "
         << neighbours.size();
      throw std::invalid_argument(os.str());
    }
    neighbour_offsets_.reserve(num_taxels_ + 1);
    neighbour_offsets_.push_back(0);
    for (std::size_t i = 0; i < num_taxels_; ++i) {
      for (int j : neighbours[i]) {
        if (j < 0 || static_cast<std::size_t>(j) >= num_taxels_ || static_cast<std::size_t>(j) == i) {
          std::ostringstream os;
          os << "SkinFilter neighbours[" << i << "]: expected indices in [0, " << num_taxels_
             << ") other than " << i << ", got " << j;
          throw std::invalid_argument(os.str());
        }
        neighbour_index_.push_back(static_cast<std::size_t>(j));
      }
      neighbour_offsets_.push_back(neighbour_index_.size());
    }
  }

  calibration_buffer_.assign(num_taxels_ * static_cast<std::size_t>(params_.calibration_frames), 0);
  baseline_.assign(num_taxels_, 0.0);
  persistence_.assign(num_taxels_, 0);
  active_.assign(num_taxels_, 0);
  activation_.assign(num_taxels_, 0.0);
}

void SkinFilter::recalibrate() {
  calibration_count_ = 0;
  calibrated_ = false;
  std::fill(persistence_.begin(), persistence_.end(), 0);
  std::fill(active_.begin(), active_.end(), 0);
  clear_outputs();
}

void SkinFilter::clear_outputs() {
  std::fill(activation_.begin(), activation_.end(), 0.0);
  summary_ = SkinSummary{};
}

void SkinFilter::finish_calibration() {
  const int frames = params_.calibration_frames;
  std::array<int, 256> hist{};
  for (std::size_t i = 0; i < num_taxels_; ++i) {
    hist.fill(0);
    for (int f = 0; f < frames; ++f) {
      ++hist[calibration_buffer_[static_cast<std::size_t>(f) * num_taxels_ + i]];
    }
    baseline_[i] = histogram_median(hist, frames);
  }
  calibrated_ = true;
}

SkinVerdict SkinFilter::update(const std::uint8_t* taxels, std::size_t n, double dt) {
  if (taxels == nullptr) return SkinVerdict::kNullFrame;
  if (n != num_taxels_) return SkinVerdict::kWrongLength;
  if (!(std::isfinite(dt) && dt > 0.0)) return SkinVerdict::kBadDt;

  if (!calibrated_) {
    std::copy(taxels, taxels + n,
              calibration_buffer_.begin() + static_cast<std::ptrdiff_t>(
                  static_cast<std::size_t>(calibration_count_) * num_taxels_));
    ++calibration_count_;
    if (calibration_count_ == params_.calibration_frames) finish_calibration();
    clear_outputs();
    return SkinVerdict::kCalibrating;
  }

  const double alpha = -std::expm1(-dt / params_.baseline_time_constant_s);  // 1 − e^(−dt/τ)
  const int persist = params_.min_persistence;
  SkinSummary s;

  // Steps 1 and 2: baseline tracking and persistence. activation_ temporarily
  // holds d_i of the active taxels (against the frozen baseline).
  for (std::size_t i = 0; i < num_taxels_; ++i) {
    const double raw = taxels[i];
    const double d = raw - baseline_[i];
    if (d > params_.contact_threshold) {
      ++s.candidates;
      persistence_[i] = std::min(persistence_[i] + 1, persist);
    } else {
      persistence_[i] = 0;
      baseline_[i] += alpha * (raw - baseline_[i]);
    }
    active_[i] = persistence_[i] >= persist ? 1 : 0;
    activation_[i] = d;
  }

  // Isolated-taxel rule and step 3: scaling.
  const double span = params_.full_scale - params_.deadband;
  const bool isolated_rule = uses_neighbours();
  for (std::size_t i = 0; i < num_taxels_; ++i) {
    if (!active_[i]) {
      activation_[i] = 0.0;
      continue;
    }
    if (isolated_rule) {
      bool has_active_neighbour = false;
      for (std::size_t k = neighbour_offsets_[i]; k < neighbour_offsets_[i + 1]; ++k) {
        if (active_[neighbour_index_[k]]) {
          has_active_neighbour = true;
          break;
        }
      }
      if (!has_active_neighbour) {
        ++s.suppressed;
        activation_[i] = 0.0;
        continue;
      }
    }
    const double a = std::clamp((activation_[i] - params_.deadband) / span, 0.0, 1.0);
    activation_[i] = a;
    if (a > 0.0) {
      ++s.active;
      s.sum += a;
      if (a > s.max) {
        s.max = a;
        s.max_taxel = static_cast<int>(i);
      }
    }
  }
  summary_ = s;
  return SkinVerdict::kOk;
}

}  // namespace skinwbc::sensors
