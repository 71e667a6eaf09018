#include "components/experiment/analysis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <stdexcept>

namespace skinwbc::experiment {

const std::array<const char*, kJoints> kJointLabels = {"Shoulder Pitch", "Shoulder Roll",
                                                       "Shoulder Yaw", "Elbow"};

namespace {
constexpr double kDeg = 180.0 / M_PI;
}

SeriesAverage::SeriesAverage(std::size_t cycles, double dt)
    : dt_(dt), count_(cycles, 0), err_(cycles), pd_(cycles), cm_(cycles), seen_(cycles, 0) {
  for (std::size_t k = 0; k < cycles; ++k) {
    err_[k].fill(0.0);
    pd_[k].fill(0.0);
    cm_[k].fill(0.0);
  }
}

void SeriesAverage::add_run(const std::vector<msg::ControlTerms>& terms) {
  std::fill(seen_.begin(), seen_.end(), 0);
  for (const auto& t : terms) {
    const auto k = static_cast<std::size_t>(t.cycle());
    if (k >= count_.size() || seen_[k] != 0 || t.n_joints() < static_cast<unsigned>(kJoints)) {
      continue;
    }
    seen_[k] = 1;
    ++count_[k];
    ++samples_;
    for (int j = 0; j < kJoints; ++j) {
      const auto u = static_cast<std::size_t>(j);
      err_[k][u] += std::abs(t.q_des()[u] - t.q()[u]) * kDeg;
      pd_[k][u] += std::abs(t.tau_pd()[u]);
      cm_[k][u] += std::abs(t.tau_cm()[u]);
    }
  }
  ++runs_;
}

double SeriesAverage::mean(const std::vector<std::array<double, kJoints>>& v, std::size_t k,
                           int j) const {
  if (count_[k] == 0) return std::numeric_limits<double>::quiet_NaN();
  return v[k][static_cast<std::size_t>(j)] / count_[k];
}

void RowBuilder::add(const std::array<double, kJoints>& mean_abs_deg) {
  reps_.push_back(mean_abs_deg);
}

TableRow RowBuilder::row() const {
  TableRow r;
  r.controller = controller_;
  r.repetitions = static_cast<int>(reps_.size());
  if (reps_.empty()) return r;
  for (int j = 0; j < kJoints; ++j) {
    const auto u = static_cast<std::size_t>(j);
    double sum = 0.0;
    for (const auto& rep : reps_) sum += rep[u];
    const double m = sum / static_cast<double>(reps_.size());
    double ss = 0.0;
    for (const auto& rep : reps_) ss += (rep[u] - m) * (rep[u] - m);
    r.mean_deg[u] = m;
    // Sample standard deviation between repetitions (0 for a single one).
    r.std_deg[u] = reps_.size() > 1 ? std::sqrt(ss / static_cast<double>(reps_.size() - 1)) : 0.0;
  }
  return r;
}

std::string format_table(const std::string& caption, const std::vector<TableRow>& rows,
                         bool with_std) {
  std::string out;
  char buf[256];
  const int w = with_std ? 17 : 15;
  std::snprintf(buf, sizeof buf, "%-14s", "Controller");
  out += buf;
  for (const char* label : kJointLabels) {
    std::snprintf(buf, sizeof buf, "%*s", w, label);
    out += buf;
  }
  out += "\n";
  for (const auto& r : rows) {
    std::snprintf(buf, sizeof buf, "%-14s", r.controller.c_str());
    out += buf;
    for (int j = 0; j < kJoints; ++j) {
      const auto u = static_cast<std::size_t>(j);
      if (with_std) {
        char cell[64];
        std::snprintf(cell, sizeof cell, "%.2f ± %.2f", r.mean_deg[u], r.std_deg[u]);
        std::snprintf(buf, sizeof buf, "%*s", w + 1, cell);  // ± is 2 bytes, 1 column
      } else {
        std::snprintf(buf, sizeof buf, "%*.2f", w, r.mean_deg[u]);
      }
      out += buf;
    }
    out += "\n";
  }
  out += caption;
  out += "\n";
  return out;
}

std::string format_markdown_table(const std::vector<TableRow>& rows) {
  std::string out = "| Controller |";
  for (const char* label : kJointLabels) out += std::string(" ") + label + " |";
  out += "\n|---|";
  for (int j = 0; j < kJoints; ++j) out += "---|";
  out += "\n";
  char buf[96];
  for (const auto& r : rows) {
    out += "| " + r.controller + " |";
    for (int j = 0; j < kJoints; ++j) {
      const auto u = static_cast<std::size_t>(j);
      std::snprintf(buf, sizeof buf, " %.2f ± %.2f |", r.mean_deg[u], r.std_deg[u]);
      out += buf;
    }
    out += "\n";
  }
  return out;
}

std::vector<double> moving_average(const std::vector<double>& y, std::size_t window) {
  std::vector<double> out(y.size(), std::numeric_limits<double>::quiet_NaN());
  if (window == 0) throw std::invalid_argument("moving_average: window must be >= 1, got 0");
  const std::size_t half = window / 2;
  for (std::size_t i = 0; i < y.size(); ++i) {
    const std::size_t lo = i >= half ? i - half : 0;
    const std::size_t hi = std::min(y.size(), i + half + 1);
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t k = lo; k < hi; ++k) {
      if (std::isnan(y[k])) continue;
      sum += y[k];
      ++n;
    }
    if (n > 0) out[i] = sum / static_cast<double>(n);
  }
  return out;
}

ContactSet contact_training_set(const std::vector<msg::ControlTerms>& terms,
                                const std::vector<msg::Wrench>& ft,
                                const std::vector<msg::ExpertActivation>& experts, int expert,
                                std::size_t stride, std::size_t max_samples) {
  if (expert < 0 || expert >= 32) {
    throw std::invalid_argument("contact_training_set: expert must be in [0, 32), got " +
                                std::to_string(expert));
  }
  if (stride == 0 || max_samples == 0) {
    throw std::invalid_argument("contact_training_set: stride and max_samples must be >= 1");
  }
  std::map<std::uint64_t, const msg::Wrench*> ft_by_cycle;
  for (const auto& w : ft) ft_by_cycle.emplace(w.cycle(), &w);
  std::map<std::uint64_t, std::uint32_t> mask_by_cycle;
  for (const auto& e : experts) mask_by_cycle.emplace(e.cycle(), e.mask());

  std::vector<std::size_t> picked;  // indices into terms
  std::vector<const msg::Wrench*> picked_ft;
  ContactSet set;
  std::uint64_t last_cycle = ~std::uint64_t{0};
  std::size_t nth = 0;
  for (std::size_t i = 0; i < terms.size(); ++i) {
    const auto& t = terms[i];
    if (t.cycle() == last_cycle) continue;  // a re-sent state answered twice
    last_cycle = t.cycle();
    const auto m = mask_by_cycle.find(t.cycle());
    const auto f = ft_by_cycle.find(t.cycle());
    if (m == mask_by_cycle.end() || f == ft_by_cycle.end()) continue;
    if ((m->second & (1u << expert)) == 0) continue;
    ++set.active_cycles;
    if (nth++ % stride != 0) continue;
    picked.push_back(i);
    picked_ft.push_back(f->second);
  }
  // Evenly thin to max_samples, deterministically.
  std::vector<std::size_t> keep;
  if (picked.size() <= max_samples) {
    for (std::size_t i = 0; i < picked.size(); ++i) keep.push_back(i);
  } else {
    for (std::size_t s = 0; s < max_samples; ++s) keep.push_back(s * picked.size() / max_samples);
  }
  set.x.resize(static_cast<Eigen::Index>(keep.size()), kJoints + 3);
  set.y.resize(static_cast<Eigen::Index>(keep.size()), kJoints);
  for (std::size_t r = 0; r < keep.size(); ++r) {
    const auto& t = terms[picked[keep[r]]];
    const auto& w = *picked_ft[keep[r]];
    const auto row = static_cast<Eigen::Index>(r);
    for (int j = 0; j < kJoints; ++j) {
      const auto u = static_cast<std::size_t>(j);
      set.x(row, j) = t.q()[u];
      set.y(row, j) = t.u()[u] - t.tau_id()[u];
    }
    for (int k = 0; k < 3; ++k) set.x(row, kJoints + k) = w.force()[static_cast<std::size_t>(k)];
  }
  return set;
}

ContactSet concatenate(const std::vector<ContactSet>& sets) {
  ContactSet out;
  Eigen::Index rows = 0;
  for (const auto& s : sets) rows += s.x.rows();
  out.x.resize(rows, kJoints + 3);
  out.y.resize(rows, kJoints);
  Eigen::Index r = 0;
  for (const auto& s : sets) {
    out.x.middleRows(r, s.x.rows()) = s.x;
    out.y.middleRows(r, s.y.rows()) = s.y;
    r += s.x.rows();
    out.active_cycles += s.active_cycles;
  }
  return out;
}

}  // namespace skinwbc::experiment
