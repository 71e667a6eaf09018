#pragma once
/// @file
/// Yamane et al.'s experiments on the simulated Atlas (Sec. V-B, V-C), run
/// as the shipped humanoid graphs with a recorder:
///   push    balance with a fixed reference pose under pushes from four
///           directions and growing impulses: the largest survived per
///           direction; Figs. 4 (COP and COM) and 5 (optimised against
///           actual vertical force, left foot) of one push;
///   teapot  the teapot motion while balancing: Figs. 7-10 (COP and COM,
///           left-foot force, left hip and right shoulder reference against
///           actual) and the tracking error per joint.
/// Results go to `out` (results.md, SVG figures, the recordings, logs).
#include <string>

namespace skinwbc::experiment {

struct YamaneOptions {
  std::string deploy_dir;           ///< where humanoid_stand.xml, humanoid_teapot.xml are
  std::string out = "yamane_results";
  int domain = 62;
  double push_time = 3.0;           ///< s, after the blend and the estimates
  double push_duration = 0.2;       ///< s
  double settle_time = 3.0;         ///< s of sim after the push
  std::string impulses = "10,20,30,40,50,60,80";  ///< N s, tried in order until one fails
  std::string body = "utorso";
  double figure_impulse = 20.0;     ///< N s, forward: the run of Figs. 4-5
  std::string solver = "analytic";  ///< of the push runs: analytic or qp
};

/// Both return a process exit code; they throw on a run that cannot start.
int run_yamane_push(const YamaneOptions& o);
int run_yamane_teapot(const YamaneOptions& o);

}  // namespace skinwbc::experiment
