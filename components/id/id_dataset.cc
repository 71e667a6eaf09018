#include "components/id/id_dataset.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace skinwbc::id {
namespace {

[[noreturn]] void bad_option(const char* field, const std::string& expected, long got) {
  throw std::invalid_argument(std::string("IdDatasetOptions: ") + field + " must be " + expected +
                              ", got " + std::to_string(got));
}

bool finite_sample(const msg::ControlTerms& s) {
  if (!std::isfinite(s.sim_time())) return false;
  for (int j = 0; j < kIdJoints; ++j) {
    if (!std::isfinite(s.q()[j]) || !std::isfinite(s.qd()[j]) || !std::isfinite(s.u()[j])) {
      return false;
    }
  }
  return true;
}

// Slope at t_e = (t_k + t_{k+1})/2 of the least-squares quadratic through
// q̇ over samples k−w+1 … k+w (Savitzky–Golay). Times are centred on t_e and
// scaled by the mean step so the 3×3 normal equations are well conditioned;
// the actual sim times are used, so a slightly uneven step is fitted as is.
void fit_acceleration(const std::vector<msg::ControlTerms>& terms, std::size_t k, int w,
                      double* qdd) {
  const std::size_t first = k + 1 - static_cast<std::size_t>(w);
  const std::size_t last = k + static_cast<std::size_t>(w);
  const double t_e = 0.5 * (terms[k].sim_time() + terms[k + 1].sim_time());
  const double h = (terms[last].sim_time() - terms[first].sim_time()) / (2.0 * w - 1.0);
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
  Eigen::Matrix<double, 3, kIdJoints> AtV = Eigen::Matrix<double, 3, kIdJoints>::Zero();
  for (std::size_t i = first; i <= last; ++i) {
    const double s = (terms[i].sim_time() - t_e) / h;
    const Eigen::Vector3d phi(1.0, s, s * s);
    AtA.noalias() += phi * phi.transpose();
    const Eigen::Map<const Eigen::Matrix<double, 1, kIdJoints>> v(terms[i].qd().data());
    AtV.noalias() += phi * v;
  }
  const Eigen::Matrix<double, 3, kIdJoints> c = AtA.ldlt().solve(AtV);
  for (int j = 0; j < kIdJoints; ++j) qdd[j] = c(1, j) / h;  // d/dt = (d/ds) / h
}

}  // namespace

IdDataset build_id_dataset(const std::vector<msg::ControlTerms>& terms,
                           const IdDatasetOptions& options) {
  const int w = options.half_window;
  if (w < 2) bad_option("half_window", ">= 2 cycles (a quadratic needs 4 points)", w);
  if (w > 100000) bad_option("half_window", "<= 100000 cycles", w);
  if (options.stride < 1) bad_option("stride", ">= 1 cycle", options.stride);
  if (options.max_samples < 1) bad_option("max_samples", ">= 1", options.max_samples);

  const std::size_t m = terms.size();
  for (std::size_t i = 0; i < m; ++i) {
    if (terms[i].n_joints() != static_cast<std::uint32_t>(kIdJoints)) {
      throw std::invalid_argument("build_id_dataset: terms[" + std::to_string(i) + "] (cycle " +
                                  std::to_string(terms[i].cycle()) + ") has n_joints = " +
                                  std::to_string(terms[i].n_joints()) + ", expected " +
                                  std::to_string(kIdJoints));
    }
  }

  // broken_before[i]: how many of the links (0,1) … (i−1,i) are broken. A
  // link (i, i+1) holds when both samples are finite, the cycle advances by
  // exactly one and the sim time increases.
  std::vector<char> ok(m);
  for (std::size_t i = 0; i < m; ++i) ok[i] = finite_sample(terms[i]) ? 1 : 0;
  std::vector<std::size_t> broken_before(m + 1, 0);
  std::size_t run = m > 0 && ok[0] ? 1 : 0, longest_run = run;
  for (std::size_t i = 0; i + 1 < m; ++i) {
    const bool linked = ok[i] && ok[i + 1] && terms[i + 1].cycle() == terms[i].cycle() + 1 &&
                        terms[i + 1].sim_time() > terms[i].sim_time();
    broken_before[i + 1] = broken_before[i] + (linked ? 0 : 1);
    run = linked ? run + 1 : (ok[i + 1] ? 1 : 0);
    longest_run = std::max(longest_run, run);
  }
  if (m > 0) broken_before[m] = broken_before[m - 1];

  // Sample k needs samples k−w+1 … k+w, i.e. links k−w+1 … k+w−1, unbroken.
  const auto uw = static_cast<std::size_t>(w);
  std::vector<std::size_t> candidates;
  std::size_t full_windows = 0;
  for (std::size_t k = uw - 1; k + uw < m; ++k) {
    const std::size_t a = k + 1 - uw, b = k + uw - 1;  // first and last link
    if (broken_before[b + 1] - broken_before[a] != 0) continue;
    ++full_windows;
    if (terms[k].cycle() % static_cast<std::uint64_t>(options.stride) == 0) candidates.push_back(k);
  }
  if (candidates.empty()) {
    std::string why = "build_id_dataset: no sample qualifies: " + std::to_string(m) +
                      " terms, longest run of contiguous finite cycles " +
                      std::to_string(longest_run) + " (a row needs 2 half_window = " + std::to_string(2 * w) + ")";
    if (full_windows > 0) {
      why += "; " + std::to_string(full_windows) + " with a full window, none with cycle % stride (" +
             std::to_string(options.stride) + ") == 0";
    }
    throw std::invalid_argument(why);
  }

  // At most max_samples rows, evenly spread over the candidates.
  const std::size_t n_max = static_cast<std::size_t>(options.max_samples);
  std::vector<std::size_t> rows;
  if (candidates.size() <= n_max) {
    rows = candidates;
  } else {
    rows.reserve(n_max);
    for (std::size_t r = 0; r < n_max; ++r) rows.push_back(candidates[r * candidates.size() / n_max]);
  }

  IdDataset out;
  const auto n = static_cast<Eigen::Index>(rows.size());
  out.X.resize(n, kIdInputs);
  out.Y.resize(n, kIdOutputs);
  out.cycles.reserve(rows.size());
  double qdd[kIdJoints];
  for (Eigen::Index r = 0; r < n; ++r) {
    const std::size_t k = rows[static_cast<std::size_t>(r)];
    const msg::ControlTerms& s = terms[k];
    fit_acceleration(terms, k, w, qdd);
    for (int j = 0; j < kIdJoints; ++j) {
      out.X(r, j) = s.q()[j];
      out.X(r, kIdJoints + j) = s.qd()[j];
      out.X(r, 2 * kIdJoints + j) = qdd[j];
      out.Y(r, j) = s.u()[j];  // held over t_k → t_{k+1}: produced q̈(t_k + dt/2)
    }
    out.cycles.push_back(s.cycle());
  }
  return out;
}

}  // namespace skinwbc::id
