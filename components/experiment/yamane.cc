#include "components/experiment/yamane.h"

#include <tinyxml2.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include "components/experiment/calandra_runs.h"  // make_dir, absolute
#include "components/experiment/svg_plot.h"
#include "components/launcher/graph_edit.h"
#include "components/launcher/graph_runner.h"
#include "components/launcher/process_group.h"
#include "components/recorder/recording.h"

namespace skinwbc::experiment {
namespace {

constexpr double kDt = 0.002;  // the humanoid graphs' control period

tinyxml2::XMLElement* find_component(tinyxml2::XMLElement* graph, const std::string& name) {
  if (auto* c = launcher::find_component(graph, name)) return c;
  throw std::runtime_error("the humanoid graph has no component '" + name + "'");
}

std::string param_of(tinyxml2::XMLElement* c, const std::string& name) {
  const char* v = launcher::find_param(c, name);
  return v != nullptr ? v : "";
}

void put(tinyxml2::XMLElement* c, const std::string& name, const std::string& value) {
  launcher::set_param(c, name, value);
}

struct Run {
  std::string graph;      // file in the deploy folder
  std::string tag;
  double duration = 6.0;
  std::string pushes;
  std::string solver;     // empty: the graph's
  bool joints = false;    // record joint_state and reference
};

struct Recorded {
  std::map<std::uint64_t, msg::HumanoidTruth> truth;
  std::map<std::uint64_t, msg::ContactForces> forces;
  std::map<std::uint64_t, msg::JointState> joints;
  std::map<std::uint64_t, msg::ReferenceSample> reference;
  std::vector<std::string> joint_names;  // the trajectory source's, the robot's order
};

template <typename T>
std::map<std::uint64_t, T> load(const std::string& dir, const std::string& topic) {
  std::map<std::uint64_t, T> m;
  for (auto& s : recording::read_all<T>(recording::topic_file(dir, topic))) m.emplace(s.cycle(), s);
  return m;
}

// The shipped graph with `run`'s changes and a recorder that every writer
// it records waits for, run to its end.
Recorded run_graph(const YamaneOptions& o, const Run& run) {
  tinyxml2::XMLDocument doc;
  const std::string src = o.deploy_dir + "/" + run.graph;
  if (doc.LoadFile(src.c_str()) != tinyxml2::XML_SUCCESS) {
    throw std::runtime_error("cannot read " + src + ": " + doc.ErrorStr());
  }
  auto* g = doc.FirstChildElement("graph");
  auto* sim = find_component(g, "sim");
  char dur[32];
  std::snprintf(dur, sizeof dur, "%g", run.duration);
  put(sim, "duration", dur);
  if (!run.pushes.empty()) put(sim, "pushes", run.pushes);
  put(sim, "expect_truth_readers", "1");
  launcher::anchor_relative_paths(g, o.deploy_dir);
  auto* traj = find_component(g, "trajectory");
  auto* wbo = find_component(g, "wbo");
  put(wbo, "expect_forces_readers", "1");
  if (!run.solver.empty()) put(wbo, "solver", run.solver);
  std::string topics = "humanoid_truth:HumanoidTruth,contact_forces:ContactForces";
  if (run.joints) {
    topics += ",joint_state:JointState,reference:ReferenceSample";
    put(sim, "expect_readers", std::to_string(std::stoi(param_of(sim, "expect_readers")) + 1));
  }
  const std::string rec_dir = o.out + "/runs/" + run.tag;
  auto* rec = launcher::add_recorder(g, "recorder", rec_dir, topics);
  put(rec, "overwrite", "true");  // a re-run of the experiment replaces its recordings
  const std::string graph_path = o.out + "/graphs/" + run.tag + ".xml";
  if (doc.SaveFile(graph_path.c_str()) != tinyxml2::XML_SUCCESS) {
    throw std::runtime_error("cannot write " + graph_path);
  }
  const std::string log_dir = o.out + "/logs/" + run.tag;
  make_dir(log_dir);
  {
    struct CleanShm {
      ~CleanShm() { launcher::clean_stale_shm(); }
    } clean_shm;
    launcher::RunnerOptions ro;
    ro.graph_path = graph_path;
    ro.domain = o.domain;
    ro.log_dir = log_dir;
    launcher::GraphRunner runner(ro);
    runner.start();
    std::string why;
    runner.wait_active(std::chrono::seconds(60));  // throws LaunchError naming what did not come up
    const auto last = static_cast<std::uint64_t>(std::llround(run.duration / kDt)) - 1;
    const auto limit = std::chrono::seconds(static_cast<int>(60 + 10 * run.duration));
    if (!runner.wait_until(
            [last](const launcher::StatusMap& st) {
              auto it = st.find("recorder");
              return it != st.end() && it->second.cycle() >= last;
            },
            limit, &why)) {
      throw std::runtime_error("run " + run.tag + " did not finish: " + why + " (logs in " + log_dir + ")");
    }
    runner.stop();
  }
  Recorded r;
  {
    std::stringstream names(param_of(traj, "joint_names"));
    for (std::string n; std::getline(names, n, ',');) r.joint_names.push_back(n);
  }
  r.truth = load<msg::HumanoidTruth>(rec_dir, "humanoid_truth");
  r.forces = load<msg::ContactForces>(rec_dir, "contact_forces");
  if (run.joints) {
    r.joints = load<msg::JointState>(rec_dir, "joint_state");
    r.reference = load<msg::ReferenceSample>(rec_dir, "reference");
  }
  return r;
}

// Standing at the end, never down on the way: the pelvis above 0.7 m
// throughout (it stands at 0.91 m) and both feet on the ground over the
// last second.
bool survived(const Recorded& r, double end, double* min_z) {
  double z = 1e9;
  bool feet = true;
  for (const auto& [c, t] : r.truth) {
    z = std::min(z, t.base_position()[2]);
    if (t.sim_time() > end - 1.0 && t.contact_mask() != 3u) feet = false;
  }
  if (min_z != nullptr) *min_z = z;
  return z > 0.7 && feet;
}

std::vector<double> split_numbers(const std::string& s) {
  std::vector<double> v;
  std::stringstream in(s);
  for (std::string tok; std::getline(in, tok, ',');) v.push_back(std::stod(tok));
  return v;
}

// Figs. 4 / 7: optimised COP, actual COP and COM along x; Figs. 5 / 8:
// optimised against actual vertical force on the left foot.
void cop_com_figures(const Recorded& r, const YamaneOptions& o, const std::string& stem,
                     const std::string& what) {
  PlotLine opt{"optimised COP", "#d62728", {}, {}}, act{"actual COP", "#2ca02c", {}, {}},
      com{"COM", "#1f77b4", {}, {}};
  PlotLine fo{"optimised", "#d62728", {}, {}}, fa{"actual", "#2ca02c", {}, {}};
  for (const auto& [c, t] : r.truth) {
    auto f = r.forces.find(c);
    if (f == r.forces.end()) continue;
    const double time = t.sim_time();
    opt.x.push_back(time);
    opt.y.push_back(f->second.cop_optimized()[0]);
    act.x.push_back(time);
    act.y.push_back(t.cop()[0]);
    com.x.push_back(time);
    com.y.push_back(t.com()[0]);
    fo.x.push_back(time);
    fo.y.push_back(f->second.optimized()[2]);
    fa.x.push_back(time);
    fa.y.push_back(t.contact_force()[2]);
  }
  write_svg({"COP and COM in x (front-aft), " + what, "time (s)", "x (m)", {opt, act, com}},
            o.out + "/" + stem + "_cop_com.svg");
  write_svg({"Vertical contact force at the left foot, " + what, "time (s)", "force (N)", {fo, fa}},
            o.out + "/" + stem + "_left_foot_force.svg");
}

// Mean |optimised − actual| vertical force per foot after the blend.
double force_error(const Recorded& r, double after) {
  double sum = 0.0;
  std::size_t n = 0;
  for (const auto& [c, t] : r.truth) {
    auto f = r.forces.find(c);
    if (f == r.forces.end() || t.sim_time() < after) continue;
    for (int foot = 0; foot < 2; ++foot) {
      sum += std::abs(f->second.optimized()[static_cast<std::size_t>(6 * foot + 2)] -
                      t.contact_force()[static_cast<std::size_t>(3 * foot + 2)]);
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : NAN;
}

void setup(const YamaneOptions& o) {
  make_dir(o.out);
  make_dir(o.out + "/graphs");
  make_dir(o.out + "/logs");
  make_dir(o.out + "/runs");
}

}  // namespace

int run_yamane_push(const YamaneOptions& opt) {
  YamaneOptions o = opt;
  o.out = absolute(o.out);
  setup(o);
  const auto impulses = split_numbers(o.impulses);
  struct Dir {
    const char* name;
    double x, y;
  };
  const Dir dirs[] = {{"forward", 1, 0}, {"backward", -1, 0}, {"left", 0, 1}, {"right", 0, -1}};
  std::printf("skinwbc experiment: Yamane et al. V-B, pushes on the standing Atlas (%s solver)\n"
              "  %.2f s pushes on '%s' at t = %.1f s, %.1f s to recover; impulses tried: %s N s\n",
              o.solver.c_str(), o.push_duration, o.body.c_str(), o.push_time, o.settle_time,
              o.impulses.c_str());
  std::ostringstream md;
  md << "| direction | largest impulse survived (N s) | first impulse that fell (N s) | lowest pelvis at the "
        "largest (m) |\n|---|---|---|---|\n";
  const double end = o.push_time + o.push_duration + o.settle_time;
  bool figures = false;
  for (const auto& d : dirs) {
    double best = 0.0, fell = NAN, best_z = NAN;
    for (double imp : impulses) {
      const double f = imp / o.push_duration;
      char pushes[160], tag[64];
      std::snprintf(pushes, sizeof pushes, "%g %s %g %g 0 %g", o.push_time, o.body.c_str(), f * d.x, f * d.y,
                    o.push_duration);
      std::snprintf(tag, sizeof tag, "push_%s_%gNs", d.name, imp);
      Run run{"humanoid_stand.xml", tag, end, pushes, o.solver, false};
      const Recorded r = run_graph(o, run);
      double min_z = 0.0;
      const bool ok = survived(r, end, &min_z);
      std::printf("  %-8s %5.1f N s: %s (pelvis down to %.3f m)\n", d.name, imp, ok ? "stands" : "falls", min_z);
      std::fflush(stdout);
      if (!figures && d.x > 0 && std::abs(imp - o.figure_impulse) < 1e-9) {
        char what[96];
        std::snprintf(what, sizeof what, "a %g N s forward push at %.1f s", imp, o.push_time);
        cop_com_figures(r, o, "fig4_5_push", what);
        std::printf("  figures: %s/fig4_5_push_cop_com.svg, fig4_5_push_left_foot_force.svg; optimised-actual "
                    "vertical force after the blend: mean |e| %.2f N per foot\n",
                    o.out.c_str(), force_error(r, 2.5));
        figures = true;
      }
      if (!ok) {
        fell = imp;
        break;
      }
      best = imp;
      best_z = min_z;
    }
    md << "| " << d.name << " | " << best << " | " << (std::isnan(fell) ? std::string("none tried fell") : std::to_string(static_cast<int>(fell)))
       << " | " << best_z << " |\n";
  }
  std::printf("\n%s", md.str().c_str());
  std::ofstream(o.out + "/push_results.md") << md.str();
  std::printf("results -> %s/push_results.md\n", o.out.c_str());
  return 0;
}

int run_yamane_teapot(const YamaneOptions& opt) {
  YamaneOptions o = opt;
  o.out = absolute(o.out);
  setup(o);
  std::printf("skinwbc experiment: Yamane et al. V-C, the teapot motion on Atlas while balancing\n");
  Run run{"humanoid_teapot.xml", "teapot", 14.0, "", "", true};
  const Recorded r = run_graph(o, run);
  double min_z = 0.0;
  const bool ok = survived(r, run.duration, &min_z);
  std::printf("  %s; pelvis down to %.3f m; optimised-actual vertical force after the blend: mean |e| %.2f N "
              "per foot\n",
              ok ? "stood throughout" : "FELL", min_z, force_error(r, 2.5));
  cop_com_figures(r, o, "fig7_8_teapot", "teapot motion");
  // Figs. 9, 10: left hip flexion-extension and right shoulder reference
  // against actual. Atlas's hip pitch is l_leg_hpy (index 18); its
  // shoulder flexion in the teapot's spout is the roll r_arm_shx (11).
  const struct {
    const char* name;
    int index;
    const char* file;
  } figs[] = {{"l_leg_hpy (left hip flexion-extension)", 18, "fig9_teapot_left_hip.svg"},
              {"r_arm_shx (right shoulder)", 11, "fig10_teapot_right_shoulder.svg"}};
  for (const auto& f : figs) {
    PlotLine ref{"reference", "#d62728", {}, {}}, act{"actual", "#2ca02c", {}, {}};
    for (const auto& [c, s] : r.joints) {
      auto it = r.reference.find(c);
      if (it == r.reference.end()) continue;
      ref.x.push_back(s.sim_time());
      ref.y.push_back(it->second.position()[static_cast<std::size_t>(f.index)]);
      act.x.push_back(s.sim_time());
      act.y.push_back(s.position()[static_cast<std::size_t>(f.index)]);
    }
    write_svg({std::string("Reference and actual joint angle: ") + f.name, "time (s)", "angle (rad)", {ref, act}},
              o.out + "/" + f.file);
  }
  // The tracking error of every joint the motion moves.
  std::ostringstream md;
  md << "| joint | reference range (rad) | rms error (rad) | max error (rad) |\n|---|---|---|---|\n";
  const int nj = r.joints.empty() ? 0 : static_cast<int>(r.joints.begin()->second.n_joints());
  for (int j = 0; j < nj; ++j) {
    double lo = 1e9, hi = -1e9, sq = 0.0, mx = 0.0;
    std::size_t n = 0;
    for (const auto& [c, s] : r.joints) {
      auto it = r.reference.find(c);
      if (it == r.reference.end()) continue;
      const double q_ref = it->second.position()[static_cast<std::size_t>(j)];
      const double e = s.position()[static_cast<std::size_t>(j)] - q_ref;
      lo = std::min(lo, q_ref);
      hi = std::max(hi, q_ref);
      sq += e * e;
      mx = std::max(mx, std::abs(e));
      ++n;
    }
    if (hi - lo < 1e-3 || n == 0) continue;
    const std::string name = j < static_cast<int>(r.joint_names.size()) ? r.joint_names[static_cast<std::size_t>(j)]
                                                                         : std::to_string(j);
    char row[200];
    std::snprintf(row, sizeof row, "| %s | %.3f | %.4f | %.4f |\n", name.c_str(), hi - lo,
                  std::sqrt(sq / static_cast<double>(n)), mx);
    md << row;
  }
  std::printf("\n%s", md.str().c_str());
  std::ofstream(o.out + "/teapot_results.md") << md.str();
  std::printf("results -> %s/teapot_results.md, figures fig7_8_teapot_*.svg, fig9_*.svg, fig10_*.svg\n",
              o.out.c_str());
  return ok ? 0 : 1;
}

}  // namespace skinwbc::experiment
