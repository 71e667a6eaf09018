/// skinwbc_experiment calandra: Calandra et al.'s experiment on the
/// simulated iCub arm, end to end, every component its own process.
///
///  1. Learned ID (sec. IV-B): one contact-free PD+ID run (rigid-body ID
///     with the CAD 20 % off) is recorded; a GP on [q, q̇, q̈] ↦ u is trained
///     from it (components/id/id_dataset.h) → models/id_gp.model.
///  2. Contact data (sec. IV-C, IV-D): one PD+ID run against the 1 L water
///     bottle and one against the bin with 2 L are recorded; the contact
///     model f_0 is a GP on [q, F] ↦ u − τ_ID over the cycles the gating
///     selected → models/cm_bottle.model (bottle only, Table II) and
///     models/cm_bottle_bin.model (both, Table III).
///  3. Tables I-III: PD, PD+ID (and, in Table I, PD+ID with the learned ID)
///     and PD+ID+CM, each over `reps` repetitions (sim seeds 1…reps, none of
///     them a training seed) without obstacle, with the bottle, and with the
///     novel bin holding 1.3 L. Each run's mean |e| per joint comes from the
///     optimizer's own tracking report (every served cycle, nothing lost).
///  4. Output: the tables in the paper's layout on stdout and in
///     results.md, and SVG plots like Figs. 4-8 (tracking error and |τ_PD|,
///     |τ_CM| averaged over repetitions) in the output folder.
///
/// Each run is the graph deploy/arm_calandra.xml with its parameters set
/// for the run (the graph actually run is kept in graphs/), in lock-step:
/// the result is a deterministic function of the seeds.
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <tinyxml2.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "components/experiment/analysis.h"
#include "components/experiment/calandra_runs.h"
#include "components/experiment/svg_plot.h"
#include "components/experiment/yamane.h"
#include "components/gp/gp_model_file.h"
#include "components/gp/gp_regression.h"
#include "components/id/id_dataset.h"
#include "components/launcher/graph_runner.h"
#include "components/runtime/inbox.h"

using namespace skinwbc;
using experiment::kJoints;
using experiment::Options;
using experiment::RunData;
using experiment::RunSpec;
using experiment::kDt;
using experiment::make_dir;
using experiment::run_graph;
using experiment::train_and_save;

namespace {

// -- a condition: several controllers × repetitions ------------------------------------

struct Controller {
  std::string label;  // as in the paper's tables
  RunSpec spec;       // tag prefix, controller, models; seed and obstacle set per rep
};

struct Condition {
  std::vector<experiment::TableRow> rows;
  // Mean |e| over the cycles the obstacle touches the forearm (the sim's
  // ground truth): where the contact model can act at all.
  std::vector<experiment::TableRow> contact_rows;
  std::size_t touching_cycles = 0;  // of the last run, for the caption
  std::vector<experiment::SeriesAverage> series;
};

Condition run_condition(const Options& o, const std::string& name, const std::string& obstacle,
                        const std::vector<Controller>& controllers) {
  Condition c;
  const auto cycles = static_cast<std::size_t>(std::llround(o.duration / kDt)) + 1;
  std::vector<experiment::RowBuilder> rows, contact_rows;
  for (const auto& ctl : controllers) {
    rows.emplace_back(ctl.label);
    contact_rows.emplace_back(ctl.label);
    c.series.emplace_back(cycles, kDt);
  }
  for (int rep = 1; rep <= o.reps; ++rep) {
    for (std::size_t i = 0; i < controllers.size(); ++i) {
      RunSpec s = controllers[i].spec;
      s.obstacle = obstacle;
      s.seed = static_cast<std::uint64_t>(rep);
      char tag[128];
      std::snprintf(tag, sizeof tag, "%s_%s_rep%02d", name.c_str(), s.tag.c_str(), rep);
      s.tag = tag;
      const RunData d = run_graph(o, s);
      rows[i].add(d.mean_abs_deg);
      if (d.touching_cycles > 0) contact_rows[i].add(d.mean_abs_contact_deg);
      c.touching_cycles = d.touching_cycles;
      c.series[i].add_run(d.terms);
      std::printf("  %-28s mean|e| deg %6.2f %6.2f %6.2f %6.2f   (%zu cycles recorded%s, %.1f s)\n",
                  tag, d.mean_abs_deg[0], d.mean_abs_deg[1], d.mean_abs_deg[2], d.mean_abs_deg[3],
                  d.terms.size(), d.complete ? "" : ", INCOMPLETE", d.wall_s);
      std::fflush(stdout);
    }
  }
  for (const auto& r : rows) c.rows.push_back(r.row());
  for (const auto& r : contact_rows) c.contact_rows.push_back(r.row());
  return c;
}

// -- figures -----------------------------------------------------------------------------

const std::array<const char*, 3> kColors = {"#1f4fd8", "#2ca02c", "#d62728"};  // blue, green, red as in the paper
const char* kJointFile[kJoints] = {"shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow"};

enum class Quantity { kError, kTauPd, kTauCm };

void plot(const Options& o, const Condition& c, const std::vector<std::size_t>& which, int joint,
          Quantity q, const std::string& file, const std::string& title) {
  experiment::PlotSpec spec;
  spec.title = title;
  spec.x_label = "time [s]";
  spec.y_label = q == Quantity::kError ? "|error| [deg]" : "|torque| [N m]";
  const std::size_t window = q == Quantity::kError ? 1 : 51;  // Figs. 5, 7 are filtered
  for (std::size_t w = 0; w < which.size(); ++w) {
    const std::size_t i = which[w];
    const auto& s = c.series[i];
    experiment::PlotLine line;
    line.label = c.rows[i].controller;
    line.color = kColors[std::min<std::size_t>(i, kColors.size() - 1)];
    std::vector<double> y(s.cycles());
    for (std::size_t k = 0; k < s.cycles(); ++k) {
      y[k] = q == Quantity::kError ? s.error_deg(k, joint)
             : q == Quantity::kTauPd ? s.tau_pd(k, joint)
                                     : s.tau_cm(k, joint);
    }
    y = experiment::moving_average(y, window);
    // Every 5th sample keeps the file small; 5 ms is far below the motion's time scale.
    for (std::size_t k = 0; k < s.cycles(); k += 5) {
      line.x.push_back(s.time(k));
      line.y.push_back(y[k]);
    }
    spec.lines.push_back(std::move(line));
  }
  experiment::write_svg(spec, o.out + "/" + file);
  std::printf("  plot → %s/%s\n", o.out.c_str(), file.c_str());
}

std::string verdicts(const std::vector<experiment::TableRow>& rows, std::size_t better,
                     std::size_t worse) {
  std::string s;
  char buf[200];
  for (int j = 0; j < kJoints; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const double d = rows[worse].mean_deg[u] - rows[better].mean_deg[u];
    std::snprintf(buf, sizeof buf, "  %-15s %s %s %s by %+.2f deg (%+.0f %%)\n",
                  experiment::kJointLabels[u], rows[better].controller.c_str(),
                  d > 0 ? "beats" : "does not beat", rows[worse].controller.c_str(), d,
                  100.0 * d / rows[worse].mean_deg[u]);
    s += buf;
  }
  return s;
}

// The same comparison over the cycles the obstacle touches the forearm.
void print_contact(const Condition& c, std::string& md) {
  if (c.contact_rows.empty() || c.contact_rows[0].repetitions == 0) return;
  char caption[200];
  std::snprintf(caption, sizeof caption,
                "During contact: mean tracking error (degrees) over the cycles the obstacle "
                "touches the forearm (%zu of the last run's).",
                c.touching_cycles);
  std::printf("\n%s\n%s", experiment::format_table(caption, c.contact_rows, false).c_str(),
              verdicts(c.contact_rows, 2, 1).c_str());
  md += std::string(caption) + "\n\n" + experiment::format_markdown_table(c.contact_rows) + "\n";
}

int run(const Options& o_in) {
  Options o = o_in;
  o.out = experiment::absolute(o.out);
  make_dir(o.out);
  make_dir(o.out + "/graphs");
  make_dir(o.out + "/logs");
  make_dir(o.out + "/models");
  const bool t1 = o.tables.find('1') != std::string::npos;
  const bool t2 = o.tables.find('2') != std::string::npos;
  const bool t3 = o.tables.find('3') != std::string::npos;
  std::printf("skinwbc experiment: Calandra et al., Tables I-III on the simulated iCub arm\n"
              "  %d repetitions of %.1f s per controller, graph %s, DDS domain %d, output %s\n",
              o.reps, o.duration, o.graph.c_str(), o.domain, o.out.c_str());
  std::fflush(stdout);
  const auto t_start = std::chrono::steady_clock::now();

  RunSpec pd;
  pd.tag = pd.controller = "pd";
  RunSpec pd_id;
  pd_id.tag = pd_id.controller = "pd_id";
  // Training runs use seeds the tables never use.
  const std::string id_model = o.out + "/models/id_gp.model";
  if (t1 || o.contact_id == "gp") {
    std::printf("\n[1] learned ID model (Calandra IV-B): contact-free PD+ID run\n");
    RunSpec s = pd_id;
    s.tag = "train_id_no_obstacle";
    s.seed = 1000;
    const RunData d = run_graph(o, s);
    id::IdDatasetOptions io;
    io.max_samples = o.max_samples;
    const auto set = id::build_id_dataset(d.terms, io);
    train_and_save(set.X, set.Y, o, id_model, "ID model [q, qd, qdd] -> u");
  }
  std::vector<std::string> cm_bottle, cm_bottle_bin;
  const std::string cm_id_model = o.contact_id;
  if (t2 || t3) {
    std::printf("\n[2] contact model (Calandra IV-C, IV-D): PD+ID runs against the obstacles\n");
    auto collect = [&](const std::string& obstacle, std::uint64_t seed) {
      RunSpec s = pd_id;
      s.tag = "train_cm_" + obstacle;
      s.obstacle = obstacle;
      s.seed = seed;
      s.id_model = cm_id_model;
      s.id_model_file = id_model;
      return run_graph(o, s);
    };
    const RunData bottle = collect("water_bottle_1l", 1001);
    const RunData bin = t3 ? collect("bin_2l", 1002) : RunData{};
    for (int e = 0; e < o.experts; ++e) {
      const auto sb = experiment::contact_training_set(bottle.terms, bottle.ft, bottle.experts, e, 2,
                                                       static_cast<std::size_t>(o.max_samples));
      std::printf("  expert %d: the gating selected it on %zu cycles with the bottle", e,
                  sb.active_cycles);
      experiment::ContactSet sbin;
      if (t3) {
        sbin = experiment::contact_training_set(bin.terms, bin.ft, bin.experts, e, 2,
                                                static_cast<std::size_t>(o.max_samples));
        std::printf(", %zu with the 2 L bin", sbin.active_cycles);
      }
      std::printf("\n");
      std::fflush(stdout);
      const std::string suffix = o.experts > 1 ? "_" + std::to_string(e) : "";
      if (t2) {
        cm_bottle.push_back(o.out + "/models/cm_bottle" + suffix + ".model");
        train_and_save(sb.x, sb.y, o, cm_bottle.back(), "contact model [q, F] -> u - tau_ID");
      }
      if (t3) {
        // Half the samples from each obstacle, the same total as Table II's model.
        const auto half = static_cast<std::size_t>(o.max_samples / 2);
        auto sb2 = experiment::contact_training_set(bottle.terms, bottle.ft, bottle.experts, e, 2, half);
        auto sbin2 = experiment::contact_training_set(bin.terms, bin.ft, bin.experts, e, 2, half);
        const auto both = experiment::concatenate({sb2, sbin2});
        cm_bottle_bin.push_back(o.out + "/models/cm_bottle_bin" + suffix + ".model");
        train_and_save(both.x, both.y, o, cm_bottle_bin.back(),
                       "contact model (bottle + 2 L bin) [q, F] -> u - tau_ID");
      }
    }
  }

  std::string md = "# Calandra et al. on the simulated iCub arm: measured tables\n\n";
  {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "Mean tracking error in degrees per joint, mean ± standard deviation over %d "
                  "repetitions of %.0f s (lock-step, sim seeds 1-%d).\n\n",
                  o.reps, o.duration, o.reps);
    md += buf;
  }
  RunSpec id_c = pd_id;
  id_c.id_model = cm_id_model;
  id_c.id_model_file = id_model;
  if (t1) {
    std::printf("\n[3] Table I: no obstacle\n");
    RunSpec gp_id = pd_id;
    gp_id.tag = "pd_gpid";
    gp_id.id_model = "gp";
    gp_id.id_model_file = id_model;
    RunSpec rb = pd_id;
    rb.tag = "pd_rbid";
    const auto c = run_condition(o, "table1", "none",
                                 {{"PD", pd}, {"PD + ID (RB)", rb}, {"PD + ID (GP)", gp_id}});
    const std::string caption =
        "TABLE I: Average tracking error (in degrees) in absence of obstacle. ID (RB): rigid-body "
        "model with masses and inertias 20 % off; ID (GP): learned from scratch.";
    std::printf("\n%s\n%s", experiment::format_table(caption, c.rows, false).c_str(),
                verdicts(c.rows, 1, 0).c_str());
    std::printf("%s", verdicts(c.rows, 2, 0).c_str());
    md += "## Table I: no obstacle\n\n" + experiment::format_markdown_table(c.rows) + "\n";
    plot(o, c, {0, 1, 2}, 2, Quantity::kError, "fig4_error_shoulder_yaw_no_obstacle.svg",
         "Fig. 4: tracking error, shoulder yaw, no obstacle (mean of repetitions)");
    plot(o, c, {0, 1, 2}, 2, Quantity::kTauPd, "fig5_tau_pd_shoulder_yaw_no_obstacle.svg",
         "Fig. 5: |tau_PD|, shoulder yaw, no obstacle (filtered)");
  }
  if (t2) {
    std::printf("\n[4] Table II: the 1 L water bottle\n");
    RunSpec cm = id_c;
    cm.tag = "pd_id_cm";
    cm.controller = "pd_id_cm";
    cm.cm_models = cm_bottle;
    RunSpec idr = id_c;
    idr.tag = "pd_id";
    const auto c = run_condition(o, "table2", "water_bottle_1l",
                                 {{"PD", pd}, {"PD + ID", idr}, {"PD + ID + CM", cm}});
    const std::string caption = "TABLE II: Average tracking error (in degrees) in presence of obstacle.";
    std::printf("\n%s\n%s", experiment::format_table(caption, c.rows, false).c_str(),
                verdicts(c.rows, 2, 1).c_str());
    md += "## Table II: 1 L water bottle\n\n" + experiment::format_markdown_table(c.rows) + "\n";
    print_contact(c, md);
    for (int j : {1, 2}) {
      plot(o, c, {0, 1, 2}, j, Quantity::kError,
           std::string("fig6_error_") + kJointFile[j] + "_bottle.svg",
           std::string("Fig. 6: tracking error, ") + kJointFile[j] + ", 1 L bottle");
    }
    plot(o, c, {2}, 2, Quantity::kTauCm, "fig7_tau_cm_shoulder_yaw_bottle.svg",
         "Fig. 7: |tau_CM|, shoulder yaw, 1 L bottle (filtered)");
    plot(o, c, {2}, 1, Quantity::kTauCm, "fig7_tau_cm_shoulder_roll_bottle.svg",
         "Fig. 7: |tau_CM|, shoulder roll, 1 L bottle (filtered)");
  }
  if (t3) {
    std::printf("\n[5] Table III: a novel obstacle, the bin with 1.3 L\n");
    RunSpec cm = id_c;
    cm.tag = "pd_id_cm";
    cm.controller = "pd_id_cm";
    cm.cm_models = cm_bottle_bin;
    RunSpec idr = id_c;
    idr.tag = "pd_id";
    const auto c = run_condition(o, "table3", "bin_1_3l",
                                 {{"PD", pd}, {"PD + ID", idr}, {"PD + ID + CM", cm}});
    const std::string caption =
        "TABLE III: Average tracking error (in degrees) in presence of an obstacle never observed "
        "before.";
    std::printf("\n%s\n%s", experiment::format_table(caption, c.rows, false).c_str(),
                verdicts(c.rows, 2, 1).c_str());
    md += "## Table III: novel obstacle (bin with 1.3 L)\n\n" +
          experiment::format_markdown_table(c.rows) + "\n";
    print_contact(c, md);
    plot(o, c, {0, 1, 2}, 1, Quantity::kError, "fig8_error_shoulder_roll_novel.svg",
         "Fig. 8: tracking error, shoulder roll, novel obstacle (1.3 L bin)");
  }
  const double minutes =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count() / 60.0;
  char buf[128];
  std::snprintf(buf, sizeof buf, "Whole experiment: %.1f min of wall time.\n", minutes);
  md += buf;
  std::ofstream(o.out + "/results.md") << md;
  std::printf("\nresults → %s/results.md (%.1f min)\n", o.out.c_str(), minutes);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "skinwbc_experiment: the papers' experiments on the simulated robots, end to end.\n"
      "  calandra   Calandra et al. Tables I-III: train the ID and contact models, then compare\n"
      "             PD, PD+ID and PD+ID+CM without obstacle, with the 1 L bottle and with a\n"
      "             novel obstacle; prints the tables and writes SVG figures.\n"
      "  yamane-push    Yamane et al. V-B: the largest push the standing Atlas survives per direction\n"
      "  yamane-teapot  Yamane et al. V-C: the teapot motion while balancing"};
  app.require_subcommand(1);
  Options o;
  o.graph = std::string(SKINWBC_SOURCE_DEPLOY_DIR) + "/arm_calandra.xml";
  auto* cal = app.add_subcommand("calandra", "Calandra et al., Tables I-III and Figs. 4-8");
  cal->add_option("--reps", o.reps, "repetitions per controller and table")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cal->add_option("--duration", o.duration, "sim seconds per run (the reference's period is 10 s)")
      ->check(CLI::Range(0.5, 600.0))
      ->capture_default_str();
  cal->add_option("--out", o.out, "output folder (tables, figures, models, graphs, logs)")
      ->capture_default_str();
  cal->add_option("--graph", o.graph, "base graph file")->check(CLI::ExistingFile)->capture_default_str();
  cal->add_option("--domain", o.domain, "DDS domain id of the runs")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  cal->add_option("--experts", o.experts, "contact experts (one skin region each)")
      ->check(CLI::Range(1, 8))
      ->capture_default_str();
  cal->add_option("--contact-id", o.contact_id, "ID model of Tables II-III: rigid_body or gp")
      ->check(CLI::IsMember({"rigid_body", "gp"}))
      ->capture_default_str();
  cal->add_option("--max-samples", o.max_samples, "GP training samples per model")
      ->check(CLI::Range(20, 4000))
      ->capture_default_str();
  cal->add_option("--restarts", o.restarts, "L-BFGS random restarts per GP output")
      ->check(CLI::Range(0, 20))
      ->capture_default_str();
  cal->add_option("--tables", o.tables, "which tables to run, e.g. 1,2,3 or 2")->capture_default_str();
  experiment::YamaneOptions yo;
  yo.deploy_dir = SKINWBC_SOURCE_DEPLOY_DIR;
  auto* push = app.add_subcommand(
      "yamane-push", "Yamane et al. V-B: pushes on the standing Atlas, the largest impulse survived per "
                     "direction, Figs. 4-5");
  auto* teapot = app.add_subcommand(
      "yamane-teapot", "Yamane et al. V-C: the teapot motion while balancing, Figs. 7-10 and tracking errors");
  for (auto* c : {push, teapot}) {
    c->add_option("--out", yo.out, "output folder (results, figures, recordings, graphs, logs)")
        ->capture_default_str();
    c->add_option("--deploy", yo.deploy_dir, "folder of humanoid_stand.xml and humanoid_teapot.xml")
        ->check(CLI::ExistingDirectory)
        ->capture_default_str();
    c->add_option("--domain", yo.domain, "DDS domain id of the runs")->check(CLI::Range(0, 232))->capture_default_str();
  }
  push->add_option("--impulses", yo.impulses, "impulses to try per direction, N s, ascending")->capture_default_str();
  push->add_option("--push-duration", yo.push_duration, "s")->check(CLI::Range(0.01, 2.0))->capture_default_str();
  push->add_option("--body", yo.body, "link pushed")->capture_default_str();
  push->add_option("--solver", yo.solver, "the optimizer's: analytic or qp")
      ->check(CLI::IsMember({"analytic", "qp"}))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    if (push->parsed()) return experiment::run_yamane_push(yo);
    if (teapot->parsed()) return experiment::run_yamane_teapot(yo);
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinwbc_experiment: %s\n", e.what());
    return 1;
  }
}
