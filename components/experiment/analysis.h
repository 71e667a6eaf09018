#pragma once
/// @file
/// What the Calandra experiment computes from its runs (plain C++, no DDS):
/// the per-cycle tracking error and torque terms averaged over repetitions
/// (Figs. 4-8), the tables of mean tracking error per joint in the paper's
/// layout (Tables I-III), and the training sets of the contact model.
///
///   e_j(t)        = q_des,j(t) − q_j(t)                      tracking error
///   table entry   = mean over repetitions r of mean_t |e_j,r(t)|, degrees
///   contact model = GP on [q, F] ↦ u − τ_ID over the cycles the gating
///                   selected (Calandra sec. IV-C: "the difference between
///                   the desired torque and the inverse dynamics model
///                   contribution τ_ID")
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "components/runtime/types.h"

namespace skinwbc::experiment {

inline constexpr int kJoints = 4;
/// The paper's column names (it writes "Shoulder Jaw" for the yaw).
extern const std::array<const char*, kJoints> kJointLabels;

/// Per-cycle mean over repetitions of |e_j| (degrees), |τ_PD,j| and
/// |τ_CM,j| (N m), for one controller in one condition.
class SeriesAverage {
 public:
  SeriesAverage(std::size_t cycles, double dt);
  /// Adds one run's samples by cycle index; cycles beyond the length and
  /// duplicates of a cycle already seen in this run are ignored.
  void add_run(const std::vector<msg::ControlTerms>& terms);
  std::size_t cycles() const { return count_.size(); }
  int runs() const { return runs_; }
  double time(std::size_t k) const { return static_cast<double>(k) * dt_; }
  /// Means at cycle k (NaN where no run had cycle k).
  double error_deg(std::size_t k, int joint) const { return mean(err_, k, joint); }
  double tau_pd(std::size_t k, int joint) const { return mean(pd_, k, joint); }
  double tau_cm(std::size_t k, int joint) const { return mean(cm_, k, joint); }
  /// Cycles of the run with samples (over all runs), for gap reporting.
  std::uint64_t samples() const { return samples_; }

 private:
  double mean(const std::vector<std::array<double, kJoints>>& v, std::size_t k, int j) const;
  double dt_;
  int runs_ = 0;
  std::uint64_t samples_ = 0;
  std::vector<std::uint32_t> count_;
  std::vector<std::array<double, kJoints>> err_, pd_, cm_;
  std::vector<std::uint8_t> seen_;  // scratch of add_run
};

/// One row of a table: a controller's per-joint mean tracking error over
/// its repetitions, with the spread between repetitions.
struct TableRow {
  std::string controller;
  std::array<double, kJoints> mean_deg{};
  std::array<double, kJoints> std_deg{};
  int repetitions = 0;
};

/// Accumulates per-repetition mean |e| (degrees) into a TableRow.
class RowBuilder {
 public:
  explicit RowBuilder(std::string controller) : controller_(std::move(controller)) {}
  void add(const std::array<double, kJoints>& mean_abs_deg);
  TableRow row() const;

 private:
  std::string controller_;
  std::vector<std::array<double, kJoints>> reps_;
};

/// The table in the paper's layout: a header "Controller  Shoulder Pitch
/// …", one line per controller, then the caption. `with_std` adds the
/// spread between repetitions as "mean ± std".
std::string format_table(const std::string& caption, const std::vector<TableRow>& rows,
                         bool with_std);
/// Same as a Markdown table (for docs/).
std::string format_markdown_table(const std::vector<TableRow>& rows);

/// A 1st-order smoothing of a series for display ("filtered for
/// visualization purposes", Figs. 5 and 7): centred moving average over
/// `window` samples; NaN samples are skipped.
std::vector<double> moving_average(const std::vector<double>& y, std::size_t window);

/// Training set of a contact expert from one run's records, joined by
/// cycle: inputs [q (4), F (3)] (the gp_expert's `input = q_force`),
/// targets u − τ_ID (4), over the cycles whose gating mask has `expert`
/// set. Every `stride`-th such cycle is kept; at most `max_samples`
/// (evenly thinned if more).
struct ContactSet {
  Eigen::MatrixXd x;  ///< n × 7
  Eigen::MatrixXd y;  ///< n × 4
  std::size_t active_cycles = 0;  ///< cycles the gating selected the expert
};
ContactSet contact_training_set(const std::vector<msg::ControlTerms>& terms,
                                const std::vector<msg::Wrench>& ft,
                                const std::vector<msg::ExpertActivation>& experts, int expert,
                                std::size_t stride, std::size_t max_samples);
/// Stacks training sets (e.g. the bottle's and the 2 L bin's).
ContactSet concatenate(const std::vector<ContactSet>& sets);

}  // namespace skinwbc::experiment
