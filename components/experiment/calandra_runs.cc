#include "components/experiment/calandra_runs.h"

#include <sys/stat.h>
#include <unistd.h>

#include <tinyxml2.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <thread>

#include "components/gp/gp_model_file.h"
#include "components/gp/gp_regression.h"
#include "components/launcher/graph_edit.h"
#include "components/launcher/graph_runner.h"
#include "components/runtime/inbox.h"

namespace skinwbc::experiment {

void make_dir(const std::string& path) {
  if (::mkdir(path.c_str(), 0755) != 0 && errno != EEXIST) {
    throw std::runtime_error("cannot create folder '" + path + "': " + std::strerror(errno));
  }
}

std::string absolute(const std::string& path) {
  if (!path.empty() && path[0] == '/') return path;
  char buf[4096];
  if (::getcwd(buf, sizeof buf) == nullptr) throw std::runtime_error("getcwd failed");
  return std::string(buf) + "/" + path;
}

// -- the run's graph: the base graph with this run's parameters ----------------

namespace {

tinyxml2::XMLElement* component(tinyxml2::XMLElement* graph, const std::string& name) {
  return launcher::find_component(graph, name);
}
using launcher::set_param;

std::string join_ints(int n, int offset) {
  std::string s;
  for (int i = 0; i < n; ++i) s += (i ? " " : "") + std::to_string(i + offset);
  return s;
}

std::string repeat(const std::string& v, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += (i ? " " : "") + v;
  return s;
}

template <typename T>
std::size_t distinct_cycles(const std::vector<T>& v) {
  std::vector<std::uint64_t> c;
  c.reserve(v.size());
  for (const auto& x : v) c.push_back(x.cycle());
  std::sort(c.begin(), c.end());
  return static_cast<std::size_t>(std::unique(c.begin(), c.end()) - c.begin());
}

}  // namespace

void write_run_graph(const Options& o, const RunSpec& run, const std::string& path) {
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(o.graph.c_str()) != tinyxml2::XML_SUCCESS) {
    throw std::runtime_error("cannot read base graph '" + o.graph + "': " + doc.ErrorStr());
  }
  auto* graph = doc.FirstChildElement("graph");
  if (graph == nullptr) throw std::runtime_error(o.graph + ": no <graph> element");
  auto need = [&](const char* name) {
    auto* c = component(graph, name);
    if (c == nullptr) {
      throw std::runtime_error(o.graph + ": the experiment needs a component named '" +
                               std::string(name) + "'");
    }
    return c;
  };
  auto* sim = need("sim");
  auto* wbo = need("wbo");
  auto* id = need("id_model");
  auto* gating = need("gating");
  auto* expert0 = need("expert0");
  const bool with_id = run.controller != "pd";
  const bool with_cm = run.controller == "pd_id_cm";

  char dur[32];
  std::snprintf(dur, sizeof dur, "%.6g", o.duration);
  set_param(sim, "duration", dur);
  set_param(sim, "seed", std::to_string(run.seed));
  set_param(sim, "obstacle", run.obstacle);
  set_param(sim, "sensors", "true");
  // joint_state readers: trajectory, wbo, [id_model], [experts]
  set_param(sim, "expect_readers",
            std::to_string(2 + (with_id ? 1 : 0) + (with_cm ? o.experts : 0)));
  set_param(wbo, "mode", run.controller);
  set_param(wbo, "n_experts", std::to_string(o.experts));
  set_param(wbo, "expect_terms_readers", "1");  // this program's recorder
  // Regions of the skin ↔ experts, one each; the experts' mask goes to the
  // experts and to this program.
  set_param(gating, "n_regions", std::to_string(o.experts));
  set_param(gating, "n_experts", std::to_string(o.experts));
  set_param(gating, "expert_region", join_ints(o.experts, 0));
  set_param(gating, "on_threshold", repeat("1.0", o.experts));
  set_param(gating, "off_threshold", repeat("0.5", o.experts));
  // Every consumer matched before cycle 0 (lock-step: a sample a reader
  // missed is waited for forever). This program reads ft and experts too.
  set_param(gating, "expect_readers", std::to_string((with_cm ? o.experts : 0) + 1));
  set_param(need("ft_reader"), "expect_readers", std::to_string(1 + (with_cm ? o.experts : 0) + 1));
  set_param(need("skin_reader"), "expect_readers", "1");
  if (with_id) {
    set_param(id, "model", run.id_model);
    if (run.id_model == "gp") {
      launcher::remove_param(id, "mass_scale");  // the rigid-body model's only
      set_param(id, "model_file", run.id_model_file);
    }
  } else {
    // The wbo's mode no longer reads tau_id: its wiring says so too.
    launcher::remove_input(wbo, "tau_id");
    launcher::drop_component(graph, "id_model");
  }
  if (with_cm) {
    set_param(expert0, "model", run.cm_models.at(0));
    if (o.experts > 1) {
      // Several experts publish tau_cm side by side (ContactTorque::expert_id
      // tells them apart): a shared output, not alternatives of one slot, so
      // no slot and no exclusive ownership, which would let one through.
      expert0->DeleteAttribute("slot");
      expert0->DeleteAttribute("strength");
      for (auto* out = expert0->FirstChildElement("output"); out != nullptr;
           out = out->NextSiblingElement("output")) {
        out->SetAttribute("shared", "true");
      }
    }
    for (int e = 1; e < o.experts; ++e) {
      auto* copy = expert0->DeepClone(&doc)->ToElement();
      copy->SetAttribute("name", ("expert" + std::to_string(e)).c_str());
      set_param(copy, "expert_id", std::to_string(e));
      set_param(copy, "model", run.cm_models.at(static_cast<std::size_t>(e)));
      graph->InsertEndChild(copy);
    }
  } else {
    launcher::remove_input(wbo, "tau_cm");
    launcher::drop_component(graph, "expert0");
  }
  if (doc.SaveFile(path.c_str()) != tinyxml2::XML_SUCCESS) {
    throw std::runtime_error("cannot write graph '" + path + "'");
  }
}

// -- one run ----------------------------------------------------------------------

RunData run_graph(const Options& o, const RunSpec& run) {
  const std::string graph_path = o.out + "/graphs/" + run.tag + ".xml";
  const std::string log_dir = o.out + "/logs/" + run.tag;
  make_dir(log_dir);
  write_run_graph(o, run, graph_path);

  launcher::RunnerOptions ro;
  ro.graph_path = graph_path;
  ro.domain = o.domain;
  ro.log_dir = log_dir;
  // Declared before the runner, so it runs after the runner (and with it
  // this process's participant) is gone: the shared-memory files Fast DDS
  // leaves behind are removed once nobody maps them.
  struct CleanShm {
    ~CleanShm() { launcher::clean_stale_shm(); }
  } clean_shm;
  launcher::GraphRunner runner(ro);
  auto& part = runner.participant();
  // Fed by Fast DDS's receive thread; drained while the run goes on.
  auto terms_in = std::make_unique<runtime::Inbox<msg::ControlTerms, 4096>>(
      part, "control_terms", runtime::qos::kControl);
  auto ft_in = std::make_unique<runtime::Inbox<msg::Wrench, 4096>>(part, "ft", runtime::qos::kControl);
  auto truth_in = std::make_unique<runtime::Inbox<msg::ContactTruth, 4096>>(
      part, "contact_truth", runtime::qos::kControl);
  auto experts_in = std::make_unique<runtime::Inbox<msg::ExpertActivation, 4096>>(
      part, "experts", runtime::qos::kControl);
  runtime::Reader<msg::TrackingReport> tracking(part, "tracking", runtime::qos::kStatus);

  RunData data;
  const auto cycles = static_cast<std::size_t>(std::llround(o.duration / kDt)) + 1;
  data.terms.reserve(cycles);
  data.ft.reserve(cycles);
  data.experts.reserve(cycles);
  msg::TrackingReport report{}, best{};
  auto drain = [&] {
    std::int64_t t = 0;
    msg::ControlTerms c{};
    while (terms_in->take(c, t)) data.terms.push_back(c);
    msg::Wrench w{};
    while (ft_in->take(w, t)) data.ft.push_back(w);
    msg::ExpertActivation e{};
    while (experts_in->take(e, t)) data.experts.push_back(e);
    msg::ContactTruth c_truth{};
    while (truth_in->take(c_truth, t)) {
      if (c_truth.mask() != 0) data.contact_cycles.push_back(c_truth.cycle());
    }
    while (tracking.take(report)) {
      if (report.samples() >= best.samples()) best = report;
    }
    return true;
  };

  const auto t0 = std::chrono::steady_clock::now();
  runner.start();
  runner.wait_active(std::chrono::seconds(120));
  std::string why;
  const bool finished = runner.wait_until(
      [](const launcher::StatusMap& st) {
        auto it = st.find("sim");
        return it != st.end() &&
               it->second.state() == static_cast<unsigned>(runtime::LifecycleState::kFinished);
      },
      std::chrono::milliseconds(static_cast<std::int64_t>(o.duration * 60'000) + 60'000), &why,
      drain);
  if (!finished) {
    runner.stop();
    throw std::runtime_error("run " + run.tag + " did not finish: " + why + " (logs in " +
                             log_dir + ")");
  }
  // Components outside the loop (the gating and F/T reader in a PD or
  // PD+ID run) may still be working through the last cycles: let them
  // finish before stopping, so every run records the same cycles.
  const std::uint64_t last = static_cast<std::uint64_t>(std::llround(o.duration / kDt)) - 1;
  auto reached = [last](const auto& v) { return !v.empty() && v.back().cycle() >= last; };
  for (auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
       std::chrono::steady_clock::now() < until;) {
    drain();
    if (reached(data.terms) && reached(data.ft) && reached(data.experts)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  runner.stop();  // the optimizer writes its final tracking report on the way out
  data.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  drain();
  const auto& died = runner.unexpected_exits();
  if (!died.empty()) {
    throw std::runtime_error("run " + run.tag + ": " + died.front().describe() + " (logs in " +
                             log_dir + ")");
  }
  // The table entry: mean |e| over cycles 0 … N−1 of the run (N = duration
  // / dt), from the recorded terms — the same cycles for every run, so the
  // result is a function of the seeds alone. (The optimizer's own report
  // may or may not include the state after the last step, depending on when
  // it was stopped.)
  const auto n_cycles = static_cast<std::size_t>(std::llround(o.duration / kDt));
  // The state after the last step (cycle N) may or may not be answered
  // before the graph is stopped: keep cycles 0 … N−1 only, the same in every
  // run.
  auto trim = [n_cycles](auto& v) {
    v.erase(std::remove_if(v.begin(), v.end(), [n_cycles](const auto& x) {
              return x.cycle() >= n_cycles;
            }),
            v.end());
  };
  trim(data.terms);
  trim(data.ft);
  trim(data.experts);
  std::vector<std::uint8_t> seen(n_cycles, 0), touching(n_cycles, 0);
  for (std::uint64_t c : data.contact_cycles) {
    if (c < n_cycles) touching[static_cast<std::size_t>(c)] = 1;
  }
  std::array<double, kJoints> sum{}, sum_contact{};
  std::size_t have = 0, have_contact = 0;
  for (const auto& t : data.terms) {
    const auto k = static_cast<std::size_t>(t.cycle());
    if (k >= n_cycles || seen[k] != 0) continue;
    seen[k] = 1;
    ++have;
    have_contact += touching[k];
    for (std::size_t j = 0; j < static_cast<std::size_t>(kJoints); ++j) {
      const double e = std::abs(t.q_des()[j] - t.q()[j]);
      sum[j] += e;
      if (touching[k] != 0) sum_contact[j] += e;
    }
  }
  data.touching_cycles = have_contact;
  for (std::size_t j = 0; j < static_cast<std::size_t>(kJoints); ++j) {
    data.mean_abs_contact_deg[j] =
        have_contact > 0 ? sum_contact[j] / static_cast<double>(have_contact) * 180.0 / M_PI : 0.0;
  }
  data.served = best.samples();
  data.complete = have == n_cycles;
  data.missing_ft = n_cycles - std::min(n_cycles, distinct_cycles(data.ft));
  data.missing_experts = n_cycles - std::min(n_cycles, distinct_cycles(data.experts));
  if (data.complete) {
    for (std::size_t j = 0; j < static_cast<std::size_t>(kJoints); ++j) {
      data.mean_abs_deg[j] = sum[j] / static_cast<double>(n_cycles) * 180.0 / M_PI;
    }
  } else {
    // Some terms were lost on the way (this process stalled): fall back on
    // the optimizer's report, which saw every cycle it served.
    if (best.samples() == 0) {
      throw std::runtime_error("run " + run.tag + ": " + std::to_string(n_cycles - have) +
                               " cycles missing from the record and no tracking report (logs in " +
                               log_dir + ")");
    }
    std::fprintf(stderr, "skinwbc_experiment: run %s: %zu of %zu cycles recorded; using the "
                 "optimizer's report (%llu cycles)\n", run.tag.c_str(), have, n_cycles,
                 static_cast<unsigned long long>(best.samples()));
    for (std::size_t j = 0; j < static_cast<std::size_t>(kJoints); ++j) {
      data.mean_abs_deg[j] = best.mean_abs_error()[j] * 180.0 / M_PI;
    }
  }
  return data;
}

// -- training -----------------------------------------------------------------------

void train_and_save(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const Options& o,
                    const std::string& path, const char* what) {
  if (x.rows() < 10) {
    throw std::runtime_error(std::string(what) + ": only " + std::to_string(x.rows()) +
                             " training samples; the run gave too little data");
  }
  gp::TrainOptions to;
  to.restarts = o.restarts;
  to.seed = 7;
  gp::TrainReport rep;
  const auto model = gp::GpModel::train(x, y, to, &rep);
  gp::save_model(model, path);
  std::printf("  %s: GP on %lld samples × %lld inputs → %lld outputs, trained in %.1f s; "
              "log marginal likelihood per output:",
              what, static_cast<long long>(x.rows()), static_cast<long long>(x.cols()),
              static_cast<long long>(y.cols()), rep.seconds);
  for (const auto& out : rep.outputs) std::printf(" %.1f", out.log_marginal_likelihood);
  std::printf("\n  → %s\n", path.c_str());
  std::fflush(stdout);
}

}  // namespace skinwbc::experiment
