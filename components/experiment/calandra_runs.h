#pragma once
/// @file
/// One run of the Calandra experiment's graph, and the GP training of its
/// models: what `skinwbc_experiment calandra` and the full-graph
/// integration test share.
///
/// A run is the base graph (deploy/arm_calandra.xml) with the run's
/// controller mode, ID model, obstacle, seed and contact models set, the
/// components it does not use dropped, and every consumer told how many
/// readers to wait for so that lock-step starts with all of them matched.
/// It is started with the launcher, followed until the sim has finished,
/// and stopped; this process records the optimizer's ControlTerms, the F/T
/// reader's wrenches and the gating's expert masks on the way.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "components/experiment/analysis.h"
#include "components/runtime/types.h"

namespace skinwbc::experiment {

inline constexpr double kDt = 0.001;  // the sim step of every graph the experiment runs

/// Settings of the experiment (the command line).
struct Options {
  int reps = 20;
  double duration = 10.0;
  std::string out = "calandra_results";
  std::string graph;
  int domain = 60;
  int experts = 1;
  std::string contact_id = "rigid_body";  // the ID of Tables II-III's PD+ID
  int max_samples = 500;
  int restarts = 2;
  std::string tables = "1,2,3";
};

struct RunSpec {
  std::string tag;
  std::string controller;  // pd | pd_id | pd_id_cm
  std::string id_model = "rigid_body";
  std::string id_model_file;
  std::string obstacle = "none";
  std::uint64_t seed = 1;
  std::vector<std::string> cm_models;  // one per expert, pd_id_cm only
};

/// What a run recorded, cycles 0 … N−1 (N = duration / dt) only.
struct RunData {
  std::array<double, kJoints> mean_abs_deg{};  // mean |e| over those cycles, degrees
  std::vector<msg::ControlTerms> terms;
  std::vector<msg::Wrench> ft;
  std::vector<msg::ExpertActivation> experts;
  /// Cycles the sim's ground truth shows an obstacle touching the forearm,
  /// and the mean |e| over those of them (degrees; 0 if none).
  std::vector<std::uint64_t> contact_cycles;
  std::size_t touching_cycles = 0;
  std::array<double, kJoints> mean_abs_contact_deg{};
  std::uint64_t served = 0;  // cycles in the optimizer's final report
  bool complete = false;     // every cycle 0 … N−1 of the terms recorded
  std::size_t missing_ft = 0, missing_experts = 0;  // cycles 0 … N−1 not recorded
  double wall_s = 0.0;
};


/// Creates `path` (one level) unless it exists; throws naming it.
void make_dir(const std::string& path);
/// `path` made absolute against the working directory.
std::string absolute(const std::string& path);
/// Writes the graph of `run` to `path`; throws naming the base graph if it
/// lacks a component the experiment edits.
void write_run_graph(const Options& o, const RunSpec& run, const std::string& path);
/// Runs `run` to the end (graph and logs under o.out) and returns what was
/// recorded. Throws naming the run and its log folder if a component dies
/// or the run does not finish.
RunData run_graph(const Options& o, const RunSpec& run);
/// Trains a GP (SE-ARD, Calandra eqs. 8-10) on x ↦ y and saves it to
/// `path` in the GP model file format; prints a line about it.
void train_and_save(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const Options& o,
                    const std::string& path, const char* what);

}  // namespace skinwbc::experiment
